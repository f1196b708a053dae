FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend backend
COPY sim_workers sim_workers
COPY migrations migrations
RUN pip install --no-cache-dir -e .
EXPOSE 8000
CMD ["dogbo", "serve", "--host", "0.0.0.0"]
