"""The reconstruction service: ``ifrecon serve`` (FastAPI on uvicorn, the ``service`` extra)."""
