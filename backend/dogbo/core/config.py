"""One settings object for the service, from the environment (prefix DOGBO_) or the command line."""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

DATABASE_FILE = "dogbo.sqlite"  # in the data directory, beside the files its rows name (dogbo.core.files)


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DOGBO_", extra="ignore")

    data_dir: Path = Field(Path("./data"), description="SQLite file, grids, previews, robot logs")
    host: str = "127.0.0.1"
    port: int = 8000
    scheduler: str | None = Field(None, description="tcp:// or tls://host:port of an existing Dask scheduler")
    tls_dir: Path | None = Field(None, description="certificates from 'dogbo tls-certs' for a tls:// scheduler")
    allow_plain_scheduler: bool = Field(False, description="allow tcp:// beyond loopback (private networks only)")
    n_workers: int = Field(default_factory=lambda: os.cpu_count() or 1)
    chunk_size: int = Field(50, ge=1, description="grid points per simulation job")
    task_retries: int = Field(2, ge=0, description="Dask retries of a lost chunk before it is marked failed")
    no_worker_timeout: float = Field(30.0, gt=0, description=(
        "seconds without any simulation worker before the pool is reported lost (and a local pool restarted)"))
    viewer_port: int = Field(0, ge=0, le=65535, description=(
        "loopback port of the 3-D view's viser server (0: a free one); browsers reach the view through the "
        "service's own port, at /viewer/"))
    auto_propose: bool = True
    demo_grid_size: int = Field(1024, ge=1, description="grid points of the demo study ('dogbo serve')")

    @property
    def database_path(self) -> Path:
        return self.data_dir / DATABASE_FILE

    @property
    def database_url(self) -> str:
        return f"sqlite:///{self.database_path}"
