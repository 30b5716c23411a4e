"""Input and output: scenario files, the command line, plots and files written whole."""
