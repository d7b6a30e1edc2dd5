"""Service settings (pydantic-settings): environment variables prefixed ``HEXAPOSE_``."""

from __future__ import annotations

import os
from functools import lru_cache
from typing import Literal

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Invalid settings are refused when the service starts."""

    model_config = SettingsConfigDict(env_prefix="HEXAPOSE_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    api_key: SecretStr | None = Field(None, description="if set, /v1 needs header X-API-Key")
    cors_origins: list[str] = Field(default_factory=list, description="empty: CORS off")
    max_body_bytes: int = Field(1_000_000, ge=1024)
    max_grid_points: int = Field(2_000_000, ge=1)
    max_samples: int = Field(200_000, ge=10, description="cap on output samples of one plan")
    max_response_bytes: int = Field(
        64_000_000, ge=100_000, description="cap on one plan's response body (estimated first)"
    )
    max_concurrency: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    max_queue: int = Field(8, ge=0, description="waiting requests beyond this get 503")
    heavy_concurrency: int = Field(
        1, ge=1, description="workers of the heavy lane (optimal, large grids), beside the light"
    )
    heavy_queue: int = Field(4, ge=0, description="heavy requests waiting beyond this get 503")
    heavy_backends: list[str] = Field(
        default_factory=list,
        description="back-ends to run in the heavy lane besides those that declare themselves "
        "heavy (BackendInfo.heavy)",
    )
    heavy_grid_points: int = Field(
        200_000, ge=1, description="workspace grids over this many poses run in the heavy lane"
    )
    retry_after_s: int = Field(1, ge=0)
    default_budget_s: float = Field(5.0, gt=0)
    max_budget_s: float = Field(30.0, gt=0)
    max_compare_backends: int = Field(8, ge=1)
    max_batch_items: int = Field(200, ge=1, description="items of one POST /v1/batch")
    nlp_cache_mb: int = Field(
        1024,
        ge=16,
        description="per worker process: the optimal back-end's built NLPs (about 50 MB each at "
        "40 nodes, 100-150 MB at 200), least recently used evicted beyond this",
    )
    codegen: Literal["auto", "off"] = Field(
        "auto",
        description="the optimal back-end's node functions (the active set's, min_time's Ipopt "
        "derivatives) compiled to C where a C compiler is found (auto), in the background, kept "
        "in codegen_dir; off: CasADi's virtual machine only",
    )
    codegen_dir: str | None = Field(
        None,
        description="the compiled node functions' on-disk cache, shared by every worker and "
        "restart (default $XDG_CACHE_HOME/hexapose/codegen, else ~/.cache/hexapose/codegen)",
    )
    codegen_max_mb: int = Field(
        256,
        ge=1,
        description="codegen_dir's bound: the least recently used compiled functions are "
        "removed beyond it",
    )
    compute: Literal["process", "thread"] = Field(
        "process", description="worker processes (parallel on every core) or threads"
    )

    @field_validator("api_key")
    @classmethod
    def _non_empty_key(cls, v: SecretStr | None) -> SecretStr | None:
        if v is not None and not v.get_secret_value().strip():
            raise ValueError("HEXAPOSE_API_KEY is set but empty: unset it to run without a key")
        return v


@lru_cache
def get_settings() -> Settings:
    return Settings()
