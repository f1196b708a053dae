# The service's image, in two stages. The first builds the operator's web UI with Node; the second is the
# Python runtime: CPU torch first (from the PyTorch CPU index, so that pip never pulls the multi-GB CUDA
# build), then the project, then the UI's build. tests/test_containers.py runs the UI stage's commands and
# checks the runtime stage's install commands against the README's.

FROM node:20-slim AS ui
WORKDIR /app/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/index.html frontend/tsconfig.json frontend/vite.config.ts ./
COPY frontend/scripts scripts
COPY frontend/src src
RUN npm run build

FROM python:3.11-slim
WORKDIR /app
ENV PIP_NO_CACHE_DIR=1 PYTHONUNBUFFERED=1
# The simulator's tick loop is compiled (setup.py, Cython): the build needs a C compiler.
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev && rm -rf /var/lib/apt/lists/*
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
COPY pyproject.toml setup.py README.md ./
COPY backend backend
COPY sim_workers sim_workers
COPY migrations migrations
RUN pip install -e .
# The server serves frontend/dist beside the editable install (dogbo.service.web_ui).
COPY --from=ui /app/frontend/dist frontend/dist
EXPOSE 8000
CMD ["dogbo", "serve", "--host", "0.0.0.0"]
