# The service at scale: the API server, a Dask scheduler, and simulation workers you can scale
# (docker compose up --scale worker=8). Inside the compose network the scheduler needs no TLS; to let
# workers on other machines join, publish 8786 only with TLS (dogbo tls-certs, then DOGBO_TLS_DIR).
services:
  scheduler:
    build: .
    command: ["python", "-m", "distributed.cli.dask_scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    expose: ["8786"]
    restart: unless-stopped

  worker:
    build: .
    command: ["dogbo", "worker", "--scheduler", "tcp://scheduler:8786", "--nworkers", "2"]
    environment:
      DOGBO_ALLOW_PLAIN_SCHEDULER: "1"
    depends_on: [scheduler]
    deploy:
      replicas: 2
    restart: unless-stopped

  server:
    build: .
    command: ["dogbo", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data",
              "--scheduler", "tcp://scheduler:8786", "--no-demo"]
    depends_on: [scheduler, worker]
    ports: ["127.0.0.1:8000:8000"]
    volumes: ["dogbo-data:/data"]
    environment:
      DOGBO_CHUNK_SIZE: "50"
      DOGBO_ALLOW_PLAIN_SCHEDULER: "1"  # compose's private network; see the header
    restart: unless-stopped

volumes:
  dogbo-data:
