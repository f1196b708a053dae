# The service at scale: the API server, a Dask scheduler, and simulation workers you can scale
# (docker compose up --scale worker=8). Inside the compose network the scheduler needs no TLS; to let
# workers on other machines join, publish 8786 only with TLS (dogbo tls-certs, then DOGBO_TLS_DIR).
# Only the API port is published: it serves the UI and the 3-D view too. The server and the workers start
# once the scheduler answers its health check; the server's own check is its /api/v1/health.
services:
  scheduler:
    build: .
    command: ["python", "-m", "distributed.cli.dask_scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    expose: ["8786"]
    healthcheck:
      test: ["CMD", "python", "-m", "dogbo.healthcheck", "http://127.0.0.1:8787/health"]
      interval: 5s
      timeout: 5s
      retries: 10
      start_period: 10s
    restart: unless-stopped

  worker:
    build: .
    command: ["dogbo", "worker", "--scheduler", "tcp://scheduler:8786", "--nworkers", "2"]
    environment:
      DOGBO_ALLOW_PLAIN_SCHEDULER: "1"
    depends_on:
      scheduler:
        condition: service_healthy
    deploy:
      replicas: 2
    restart: unless-stopped

  server:
    build: .
    command: ["dogbo", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data",
              "--scheduler", "tcp://scheduler:8786", "--no-demo", "--public-url", "http://127.0.0.1:8000"]
    depends_on:
      scheduler:
        condition: service_healthy
      worker:
        condition: service_started
    ports: ["127.0.0.1:8000:8000"]
    volumes: ["dogbo-data:/data"]
    environment:
      DOGBO_CHUNK_SIZE: "50"
      DOGBO_ALLOW_PLAIN_SCHEDULER: "1"  # compose's private network; see the header
    healthcheck:
      test: ["CMD", "python", "-m", "dogbo.healthcheck", "http://127.0.0.1:8000/api/v1/health"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 60s
    restart: unless-stopped

volumes:
  dogbo-data:
