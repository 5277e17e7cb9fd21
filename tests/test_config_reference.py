"""docs/configuration.md is generated from the schema (hybridforce.config.reference).

The file must be exactly what the generator prints, so that the key table
never drifts from the keys the loader admits; the schema's hand-written
defaults must agree with the code that applies them.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

from hybridforce.config import schema
from hybridforce.config.reference import COMMAND, reference_markdown

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "configuration.md"


def test_docs_configuration_md_is_generated_from_the_schema() -> None:
    assert DOC.read_text(encoding="utf-8") == reference_markdown(), (
        "docs/configuration.md is not what the schema generates; regenerate it with\n"
        f"    {COMMAND}\n"
        "(run from the repository root, with this checkout on PYTHONPATH)"
    )


def test_the_entry_point_prints_the_reference() -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "hybridforce.config.reference"],
        capture_output=True, text=True, encoding="utf-8", env=env, timeout=60, cwd=REPO,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no runpy warning: the package does not import the module
    assert proc.stdout == reference_markdown()


def test_every_key_has_a_row() -> None:
    text = reference_markdown()
    for section in (*schema.SECTIONS, schema.SWEEP_SECTION):
        for key in section.keys:
            assert f"| `{section.name}.{key.name}` |" in text


def test_a_unit_in_a_keys_comment_is_its_unit() -> None:
    """dump_config_yaml's comment ("N/mm, ...") and the reference's unit column agree."""
    keys = [k for s in (*schema.SECTIONS, schema.SWEEP_SECTION) for k in s.keys]
    units = {k.unit.replace("²", "^2") for k in keys if k.unit}
    for key in keys:
        prefix = key.doc.partition(", ")[0]
        if prefix in units:
            assert prefix == key.unit.replace("²", "^2"), key.name


def test_the_sweep_defaults_are_the_sweep_options() -> None:
    from hybridforce.studies.sweep import SweepOptions

    options = {f.name: f.default for f in dataclasses.fields(SweepOptions)}
    for key in (*schema.SWEEP_NUMBERS, *schema.SWEEP_CHOICES):
        stated = str(key.default).strip("`")
        want = options[key.name]
        assert stated == (want if isinstance(want, str) else f"{want:g}"), key.name
