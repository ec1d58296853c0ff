"""`teachbot learn`."""

from __future__ import annotations

from teachbot.errors import NotAvailableYet


def run(args) -> int:
    raise NotAvailableYet("`teachbot learn` is not available yet.")
