"""hexapose HTTP service (FastAPI) over the numeric core in ``planners``."""

import os

# The core runs thousands of tiny matrix operations per request: BLAS worker threads only
# contend with the request threads (measured: bench/bench_api.py). Set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
