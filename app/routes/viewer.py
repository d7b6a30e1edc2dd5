"""GET /viewer: the plan viewer page and its assets, served by the service (no CDN): its own
HTML, CSS and script, and plotly.js from the installed plotly package."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, Response

HERE = Path(__file__).resolve().parent.parent / "viewer"
ASSETS = {"viewer.js": "text/javascript", "viewer.css": "text/css"}

router = APIRouter(include_in_schema=False)


@cache
def plotly_js() -> Path:
    """The plotly.min.js bundled with the plotly package (a dependency)."""
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


@router.get("/viewer")
async def viewer() -> HTMLResponse:
    return HTMLResponse((HERE / "index.html").read_text())


@router.get("/viewer/plotly.min.js")
async def plotly_asset() -> Response:
    return FileResponse(plotly_js(), media_type="text/javascript")


@router.get("/viewer/{name}")
async def asset(name: str) -> Response:
    if name not in ASSETS:
        return Response(status_code=404)
    return FileResponse(HERE / name, media_type=ASSETS[name])
