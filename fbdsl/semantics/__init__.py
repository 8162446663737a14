"""The living definition of the semantics: the scalar reference interpreter, the reference mode
machine and the set mathematics (areas, moments) every backend folds from."""
