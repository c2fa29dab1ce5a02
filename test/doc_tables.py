"""Shared checks of the documents whose tables a script regenerates from committed data."""

import importlib.util
from pathlib import Path


def load_script(path: Path, name: str):
    """Import a table script (docs/*/make_tables.py) as a fresh module."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_tables_current(script, doc: Path) -> None:
    """Every table block of `doc` equals the script's regeneration of it, and none is empty."""
    regenerated = script.render()
    written = script.doc_tables(doc.read_text(encoding="utf8"))
    assert set(written) == set(regenerated), f"{doc.name} table blocks differ from the script's render()"
    for name, text in regenerated.items():
        assert text.strip(), f"table {name} is empty"
        assert written[name] == text, f"table {name} of {doc.name} is stale: run {script.__file__} --write"
