# spm-planner service image: the project installed without its dev extra, run as a non-root user.
#   docker build -t spm-planner . && docker run -p 8000:8000 spm-planner
# tests/test_dockerfile.py replays the COPY, RUN, ENV, WORKDIR and CMD lines below in a fresh
# virtual environment (no Docker engine needed); keep each RUN a plain `a && b` chain.
FROM python:3.11.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# Sources go to /src only to be installed as a package; they are not kept in the image.
COPY pyproject.toml README.md /src/
COPY planner /src/planner
COPY api /src/api
RUN python -m pip install --no-cache-dir /src && rm -rf /src

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin spm
USER spm
WORKDIR /home/spm

EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"]
CMD ["python", "-m", "uvicorn", "api.main:app", "--host", "0.0.0.0", "--port", "8000"]
