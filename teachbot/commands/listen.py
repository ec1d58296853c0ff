"""`teachbot listen`."""

from __future__ import annotations

from teachbot.errors import NotAvailableYet


def run(args) -> int:
    raise NotAvailableYet("`teachbot listen` is not available yet.")
