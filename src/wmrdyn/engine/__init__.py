"""The engine: one simulator for any model that describes itself (see ``protocol``), its kernels and results."""
