"""Model files on disk, below both training (which writes them) and inference (which reads them).

:mod:`.checkpoint` reads and writes weights (safetensors), JSON records and resumable training
state, never unpickling anything; :mod:`.weights` loads a file into a module, every shape checked
before anything is allocated; :mod:`.pretrained` knows the model folder's layout (file names, the
shipped default, normaliser files, the refined decoder's provenance check).
"""
