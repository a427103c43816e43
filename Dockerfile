# spm-planner service image: the project installed without its dev extra, run as a non-root user.
#   docker build -t spm-planner . && docker run -p 8000:8000 spm-planner
# tests/test_dockerfile.py replays the COPY, RUN, ENV, WORKDIR and CMD lines below in a fresh
# virtual environment (no Docker engine needed); keep each RUN a plain `a && b` chain.
FROM python:3.11.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    SPM_CACHE_DIR=/opt/spm-planner/cache \
    NUMBA_CACHE_DIR=/opt/spm-planner/numba

# A C compiler for the collocation's point functions (planner/planners/collocation/native.py):
# the default model's are compiled below, at the build, into SPM_CACHE_DIR, which the service's
# user reads but cannot write; another working mode or model runs in CasADi's virtual machine.
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev && rm -rf /var/lib/apt/lists/*

# Sources go to /src only to be installed as a package; they are not kept in the image. The
# dependencies are the exact, hashed versions of requirements.lock (`make lock` writes it); the
# project itself is then installed without dependencies.
COPY pyproject.toml README.md requirements.lock /src/
COPY planner /src/planner
COPY api /src/api
RUN python -m pip install --no-cache-dir --require-hashes -r /src/requirements.lock && python -m pip install --no-cache-dir --no-deps /src && rm -rf /src
RUN python -m planner.planners.collocation && python -m api.plan

# The numba loops (planner/jit.py), compiled by the warm-up above into NUMBA_CACHE_DIR: numba
# reads a cache only from a directory it may write, so the service's user owns it.
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin spm
RUN chown -R 10001 /opt/spm-planner/numba
USER spm
WORKDIR /home/spm

EXPOSE 8000
# Ready (200) once every solver process has started and run its warm-up plan; 503 while
# starting and while draining after SIGTERM (urlopen raises on a 503: the check fails).
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4).status != 200)"]
# Exec form: uvicorn is PID 1 and gets docker stop's SIGTERM itself. The service then drains for
# up to SPM_DRAIN_TIMEOUT (default 25 s), longer than docker stop's default 10 s: stop it with
# `docker stop --time 30` (compose: stop_grace_period: 30s; Kubernetes' default 30 s is enough).
STOPSIGNAL SIGTERM
CMD ["python", "-m", "uvicorn", "api.main:app", "--host", "0.0.0.0", "--port", "8000"]
