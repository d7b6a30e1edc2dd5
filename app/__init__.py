"""hexapose HTTP service (FastAPI) over the numeric core in ``planners``."""
