"""The rig's components, one per file, each a set of pure numba-compiled functions
that cite the paper's equations. Functions return a value and its derivatives, so the
assembled system (model/system.py) can build its analytic Jacobian by the chain rule."""
