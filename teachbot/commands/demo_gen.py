"""`teachbot demo-gen`."""

from __future__ import annotations

from teachbot.errors import NotAvailableYet


def run(args) -> int:
    raise NotAvailableYet("`teachbot demo-gen` is not available yet.")
