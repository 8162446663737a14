"""The C backend: the code writer, the controller and mode-machine generators, templates, the
standalone CSV driver and the build/load step (cc, cache, ctypes)."""
