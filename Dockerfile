FROM python:3.11-slim
WORKDIR /app
# The simulator's tick loop is compiled (setup.py, Cython): the build needs a C compiler.
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev && rm -rf /var/lib/apt/lists/*
COPY pyproject.toml setup.py README.md ./
COPY backend backend
COPY sim_workers sim_workers
COPY migrations migrations
RUN pip install --no-cache-dir -e .
EXPOSE 8000
CMD ["dogbo", "serve", "--host", "0.0.0.0"]
