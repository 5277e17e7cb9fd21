"""Rendering: tables, JSON, CSV, Markdown, HTML and figures. It never computes a result.

``formats`` (JSON, CSV, Markdown), ``terminal`` (tables that fit a terminal,
plain or through rich), ``tables`` (each command's tables), ``html`` (the
report page), ``figures`` (a report's figures as PNG), ``plots`` (the
matplotlib figures).
"""

__all__: list[str] = []
