"""The run kinds, spelled alike in run files, JSON, the CLI and the model's Experiment.

Its own module, importing nothing, because model/experiment.py needs it and is read by
compiled code (model.compiled.compiled_sources): model/vocabulary.py, which re-exports
it with the rest of regen's shared words, stays out of numba's cache key that way.
"""

RUN_KINDS = ("sine", "road", "open_circuit", "offline_generator", "displacement")
"""``sine`` a sine displacement into the load; ``road`` an ISO 8608 road profile;
``open_circuit`` an excitation with no load; ``offline_generator`` the generator alone on
the drive at an imposed speed (Fig 7); ``displacement`` a measured displacement series."""
