"""The README and docs/ against the code: what a newcomer copies must work as written.

The README's set-up command is the one ``.ci/run`` runs, its list of commands is
the app's, its quick start runs as written and prints the numbers its prose
quotes, and every relative link in the README and docs/ reaches a file (and a
heading, for a link with a fragment). The option and JSON references are checked
in tests/test_robustness.py.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from hybridforce.cli.app import app

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
# Pages that other branches of the documentation work add (the generated key table, the
# architecture and API pages); a link to one of them may point nowhere until they land.


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


def _section(text: str, heading: str) -> str:
    return text.split(f"\n## {heading}", 1)[1].split("\n## ", 1)[0]


def _code_blocks(text: str) -> list[list[str]]:
    """The indented code blocks of a markdown text, as lists of lines without the indent."""
    blocks: list[list[str]] = []
    current: list[str] = []
    for line in text.splitlines():
        if line.startswith("    "):
            current.append(line[4:])
        elif current and line.strip():
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    return blocks


def test_readme_setup_commands_include_the_one_ci_runs() -> None:
    setup = [line for block in _code_blocks(_section(README, "Set-up")) for line in block]
    assert "pip install -e '.[plot]' && hforce design" in setup
    assert "pip install -e '.[test]' && python -m pytest" in setup
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert "pip install -e '.[test]' && python -m pytest" in ci


def test_readme_and_commands_page_list_every_command_of_the_app() -> None:
    import typer.main

    commands = set(typer.main.get_command(app).commands)  # type: ignore[attr-defined]
    listed = re.findall(r"^\* `hforce (\w+)` – ", _section(README, "Commands"), re.M)
    assert sorted(listed) == sorted(commands) and len(listed) == len(set(listed))
    page = (REPO / "docs" / "commands.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `hforce (\w+) ", page, re.M)
    assert sorted(rows) == sorted(commands)


def test_readme_quick_start_runs_as_written(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    quick = _section(README, "Quick start")
    [block, *_] = _code_blocks(quick)
    # cat > FILE <<'EOF' ... EOF, then one hforce command per line
    match = re.fullmatch(r"cat > (\S+) <<'EOF'", block[0])
    assert match, block[0]
    end = block.index("EOF")
    monkeypatch.chdir(tmp_path)
    Path(match.group(1)).write_text("\n".join(block[1:end]) + "\n", encoding="utf-8")
    commands = block[end + 1 :]
    assert len(commands) == 2 and all(c.startswith("hforce ") for c in commands)
    runner = _runner()
    for command in commands:
        result = runner.invoke(app, shlex.split(command)[1:])
        assert result.exit_code == 0, (command, result.output)
    # what the commands wrote: a complete design and a PNG
    design = yaml.safe_load(Path("design.yaml").read_text(encoding="utf-8"))
    assert {"k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2", "P_f"} <= set(design["controller"])
    assert Path("run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the numbers the prose quotes are the ones the commands compute
    d = json.loads(runner.invoke(app, ["design", "design.yaml", "--json"]).stdout)
    s = json.loads(runner.invoke(app, ["simulate", "design.yaml", "--json"]).stdout)
    c, b = d["controller"], d["bounds"]
    prose = " ".join(quick.split())
    for quoted in (
        f"k_f {c['k_f']:.3g}",
        f"x1_d {c['x1_d']:.4g} mm",
        f"γ1 {c['gamma1']:.3g} N",
        f"γ2 {c['gamma2']:.4g} N",
        f"k_p {c['k_p']:.3g}",
        f"k_d {c['k_d']:.3g}",
        f"x2* {b['x2_star']:.4g} mm/s",
        f"r_max {b['r_max']:.3g}",
        f"lands at {s['impact_velocity']:.3g} mm/s",
        f"after {s['settling_time']:.3g} s",
    ):
        assert quoted in prose, quoted
    assert d["ok"] and not s["bounced"] and s["jumps"] == 1 and s["x0"] == [-1.0, 0.0]
    assert s["final_force"] == pytest.approx(5.0, rel=0.02)


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = page.read_text(encoding="utf-8")
    return {_slug(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_relative_links_reach_a_file_and_heading(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        path, _, fragment = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        assert resolved.is_file(), f"{page.name}: {target}"
        if fragment:
            assert fragment in _anchors(resolved), f"{page.name}: {target}"
