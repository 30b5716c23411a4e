"""The wheels: wheel kinds and their constraints, steering linkages, the wheeled robot and its presets."""
