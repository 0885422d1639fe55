"""docs/BASELINES.md as the studies write it: prose from templates, in two parts.

The report's prose blocks live in ``results_report.md`` beside this module (``<!-- name -->``
... ``<!-- end -->``), the v0 study's hand-written discussion in ``results_notes.md``. The
document holds the v1 part first and the v0 study below a marker line, as history; each
study rewrites its own part and keeps the other as it is.
"""
from __future__ import annotations

import re
from pathlib import Path

TEMPLATES = Path(__file__).with_name("results_report.md")
NOTES = Path(__file__).with_name("results_notes.md")
V0_MARKER = "<!-- v0 study (history): python -m agents.results --set v0 -->"


def templates() -> dict[str, str]:
    """The report's prose blocks, by name."""
    return dict(re.findall(r"<!-- ([\w-]+) -->\n(.*?)\n<!-- end -->", TEMPLATES.read_text(), re.S))


def split(text: str) -> tuple[str, str]:
    """(the v1 part, the v0 history) of the document; a document without the marker is
    all history (it predates the v1 study)."""
    if V0_MARKER in text:
        v1, v0 = text.split(V0_MARKER, 1)
        return v1.rstrip() + "\n", v0.lstrip("\n")
    return "", text


def write_part(doc: Path, part: str, text: str) -> Path:
    """Replace the ``part`` ("v1" or "v0") of the document ``doc`` by ``text``, keeping the
    other part as it is."""
    doc = Path(doc)
    v1, v0 = split(doc.read_text()) if doc.exists() else ("", "")
    if part == "v1":
        out = text + "\n" + V0_MARKER + "\n\n" + v0
    else:
        out = v1 + "\n" + V0_MARKER + "\n\n" + text if v1 else text
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(out)
    return doc
