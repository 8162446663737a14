"""The NumPy backend: the code writer, the controller and mode-machine generators, loading."""
