"""Where the repository's files are, for every test."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
GRAMMARS = REPO / "grammars"
DOCS = REPO / "docs"
