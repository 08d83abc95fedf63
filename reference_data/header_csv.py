"""Reading the data files of this package: a block of ``# key: value`` header lines (title,
citation, provenance, definitions, caveats), then a CSV table."""
from __future__ import annotations

import io
import os
from importlib import resources
from pathlib import Path

import pandas as pd


def parse(text: str) -> tuple[dict, pd.DataFrame]:
    """(header attributes as strings, table) of a data file's text."""
    attrs = {}
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        key, _, value = line[1:].partition(":")
        attrs[key.strip()] = value.strip()
    return attrs, pd.read_csv(io.StringIO(text), comment="#")


def read_file(path: str | os.PathLike) -> tuple[dict, pd.DataFrame]:
    """(header attributes, table) of the data file at ``path``."""
    return parse(Path(path).read_text(encoding="utf-8"))


def read(name: str, float_attrs: tuple[str, ...] = ()) -> tuple[dict, pd.DataFrame]:
    """(header attributes, table) of the package's file ``name``; ``float_attrs`` are read as numbers."""
    attrs, table = parse(resources.files(__package__).joinpath(name).read_text(encoding="utf-8"))
    for key in float_attrs:
        attrs[key] = float(attrs[key])
    return attrs, table
