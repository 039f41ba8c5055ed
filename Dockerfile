# The hexatest console: `docker compose up` runs it with PostgreSQL (docs/deployment.md), or alone:
#   docker build -t hexatest .
#   docker run -p 8000:8000 -p 8080:8080 -v hexatest-data:/data --ulimit rtprio=99 hexatest
FROM python:3.11-slim-bookworm

# Every native library ships inside the wheels except two that the manylinux policy leaves to the
# system: Pinocchio's Python module links the OpenMP runtime (libgomp.so.1), and the Boost
# libraries bundled with it link libquadmath.so.0.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libquadmath0 \
    && rm -rf /var/lib/apt/lists/*

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

RUN useradd --create-home --uid 1000 --user-group hexatest

WORKDIR /app

# The dependencies in their own layer, rebuilt only when pyproject.toml changes: install the
# project with empty package folders, which pulls every dependency and nothing of the source.
COPY pyproject.toml README.md ./
RUN mkdir engine server \
    && python -m pip install -e . \
    && rm -rf engine server hexatest.egg-info

# Then the source tree. An editable install on purpose: server/paths.py finds profiles/,
# migrations/, alembic.ini and web/ next to the packages, so the packages stay in /app.
COPY . .
RUN python -m pip install --no-deps -e . \
    && mkdir /data \
    && chown hexatest:hexatest /data

# Settings for a container (every HEXATEST_* variable can be overridden, see server/settings.py).
# The 3-D view must listen on all interfaces to be reachable through the published port. The
# source tree is read-only for the console user, so numba keeps its compiled kernels in $HOME.
ENV HEXATEST_DATA_DIR=/data \
    HEXATEST_HOST=0.0.0.0 \
    HEXATEST_VISER_HOST=0.0.0.0 \
    NUMBA_CACHE_DIR=/home/hexatest/.cache/numba

USER hexatest
VOLUME ["/data"]
EXPOSE 8000 8080

# Liveness: /api/health answers 200 once the console runs and its database answers.
HEALTHCHECK --interval=15s --timeout=5s --start-period=120s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request as u; u.urlopen('http://127.0.0.1:%s/api/health' % os.environ.get('HEXATEST_PORT', '8000'), timeout=4)"]

CMD ["hexatest", "serve", "--host", "0.0.0.0"]
