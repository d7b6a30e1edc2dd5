# hexapose service image: docker build -t hexapose . && docker run -p 8000:8000 hexapose
FROM python:3.11-slim AS build
WORKDIR /src
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
COPY pyproject.toml README.md ./
COPY planners ./planners
COPY app ./app
COPY sdk ./sdk
RUN python -m venv /opt/venv \
 && /opt/venv/bin/pip install --upgrade pip \
 && /opt/venv/bin/pip install .

FROM python:3.11-slim AS runtime
ENV PATH=/opt/venv/bin:$PATH PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    MPLCONFIGDIR=/tmp/matplotlib HEXAPOSE_HOST=0.0.0.0 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 \
    NUMBA_CACHE_DIR=/var/cache/hexapose/numba HEXAPOSE_CODEGEN_DIR=/var/cache/hexapose/codegen
# the slim image has no C compiler, so the optimal back-end's node code runs on CasADi's VM; an
# image derived from this one with gcc and libc6-dev installed compiles it into this cache
RUN useradd --system --uid 10001 --no-create-home hexapose \
 && mkdir -p /var/cache/hexapose/numba /var/cache/hexapose/codegen \
 && chown -R 10001 /var/cache/hexapose
COPY --from=build /opt/venv /opt/venv
USER 10001
# compile the numba kernels (joint pass, verifier, workspace grid, quintic bounds) into the image's cache, the user's own
RUN python -c "import planners.trajectory as t, planners.verify_legs as v, planners.workspace as w, planners.backends.quintic_bounds as q; t.warm_up(); v.warm_up(); w.warm_up(); q.warm_up()"
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s --retries=3 \
  CMD ["python", "-c", "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"]
CMD ["hexapose", "serve", "--host", "0.0.0.0", "--port", "8000"]
