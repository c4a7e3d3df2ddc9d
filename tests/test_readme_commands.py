"""Every command example in README.md runs, as written, and prints what the README says.

The fenced ``sh`` blocks of README.md are read; every ``towline ...`` line in them must have an
entry in COMMANDS below (a README command without one fails test_every_readme_command_is_tested),
and each entry runs the command through the installed ``towline`` script in one shared temporary
folder (with the repository's examples/ copied in, and the README's ``# speed-radius.toml``
block written out), after the commands it needs.  A command's checks: its exit code, and text
its output must contain.  The few that take longer than a few seconds are marked slow.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
VENV_BIN = Path(sys.executable).parent


def fenced_blocks(text: str) -> list[tuple[str, list[str]]]:
    """(language, lines) of every fenced block of a Markdown text."""
    out, lang, cur = [], None, []
    for line in text.splitlines():
        m = re.match(r"^```(\w*)\s*$", line)
        if m and lang is None:
            lang, cur = m.group(1), []
        elif line.startswith("```") and lang is not None:
            out.append((lang, cur))
            lang = None
        elif lang is not None:
            cur.append(line)
    return out


def readme_commands() -> list[str]:
    """The ``towline`` command lines of the README's sh blocks, comments stripped."""
    cmds = []
    for lang, lines in fenced_blocks(README.read_text()):
        if lang != "sh":
            continue
        for line in lines:
            cmd = line.split(" #")[0].strip()
            if cmd.startswith("towline "):
                cmds.append(cmd)
    return cmds


@dataclass(frozen=True, kw_only=True)
class Expect:
    rc: int = 0
    out: tuple[str, ...] = ()  # regular expressions, each must be found in stdout + stderr
    absent: tuple[str, ...] = ()  # regular expressions none of which may be found
    files: tuple[str, ...] = ()  # each must exist afterwards (relative to the folder)
    needs: tuple[str, ...] = ()  # README commands to run first
    slow: bool = False


SLED = "towline simulate --scenario examples/towed-sled.toml --stepper implicit --out runs/sled"
CHECKPOINT = "towline simulate --stepper implicit --max-time 3000s --checkpoint ck.npz"

# the run's status is its last leg's: the turn leg must have converged too
TURN_SETTLED = r"leg 1 \(turn[^\n]*\(converged at t = "

COMMANDS: dict[str, Expect] = {
    "towline steady": Expect(out=("1 steady solution", r"N = 40,", r"\n 1 stable ")),
    "towline steady --preset fig8-left --speed 8kn --radius 1500ft":
        Expect(out=("left lay", "8 kn", "steady solution")),
    "towline steady --radius inf --speed 4kn --set tow.current=0.5kn":
        Expect(out=("straight tow at 2.058 m/s", "current 0.2572 m/s against the course")),
    # the figures README.md and docs/reference.md quote for the sled: R0 202.7 m, depth
    # 605.7 m, 9782 N at the ship (the row: R0, depth, T body, T vehicle)
    "towline steady --scenario examples/towed-sled.toml":
        Expect(out=(r" 1 +202\.6[5-9]\d* +605\.[6-7]\d* +\d+\.\d+ +978[12]\.\d+ ",)),
    "towline steady --json out.json --points 201": Expect(files=("out.json",)),
    # the figures of README.md's "Real tows" section (the rows: R0, depth, T body, T vehicle;
    # depth, behind, to starboard)
    "towline steady --scenario examples/depressor-tow.toml":
        Expect(out=(r"\n 1 +707\.58\d* +432\.65\d* +\d+\.\d+ +8530\.\d+ ",)),
    "towline steady --scenario examples/sheared-current.toml":
        Expect(out=(r"\n 1 +373\.6\d* +\d+\.\d+ +51\.[78]\d* ",)),
    "towline simulate --scenario examples/payout-turn.toml --no-logs":
        Expect(out=("status: converged",
                    r"body depth \(m\) +35\.97\d* +55\.3\d* +35\.97\d* +0 +62\.9\d* +102 ",
                    r"deployed length \(m\) +150 +250 +150 +0 +250 ")),
    "towline simulate --scenario examples/ship-turn.toml --no-logs":
        Expect(out=("status: finished", r"leg 1 \(track, 300 s\)")),
    "towline validate --case grading-straight-tow --case grading-turn":
        Expect(out=("0 failing", r"N=40 graded: depth error +3\.7\d*e-05",
                    r"N=40 graded: body-end segment T error / T\(l\) +5\.[56]\d*e-04",
                    r"N=40 mild: straight-tow depth error +6\.2\d*e-04",
                    r"N=40 mild: straight-tow body-end segment T error / T\(l\) +0\.0077\d*",
                    r"N=40 mild: turn radius error vs uniform's +0\.0039[5-9]\d* +0\.0038",
                    r"best grading: turn radius error \(stays above the 0\.2 % target\) +0\.0036",
                    r"N=60 mild: turn radius error +0\.0017\d*", r"\(uniform: 2\.46 %\)")),
    "towline steady --stability 80": Expect(out=("N = 80,", r"\n 1 stable ")),
    "towline steady sweep --param speed --values 2kn:10kn:9 --out figs/":
        Expect(out=("over 9 values", "1 branch"),
               files=("figs/side.png", "figs/plan.png", "figs/summary.png")),
    # every row solved: K_s needs a lay, which fig8-left has (fig5's circular cable has none)
    "towline steady sweep --preset fig8-left --param ks --values 0,5,10,20":
        Expect(out=("over 4 values", r"\n +20 +1 +0 +\d", "1 branch"), absent=("expected",)),
    "towline simulate": Expect(out=("status: converged",), slow=True),
    # the transient answers README.md quotes for the default case (ft and lbf)
    "towline simulate --stepper rk4 --units marine --plot figs --no-logs":
        Expect(out=(r"body depth \(ft\)\s+1307\.01\s+5428\.44\s+1307\.01\s+0\s+5529\.21\s+2459"
                    r"\s+101 \(2\.4 %\)\s+2861 s",
                    r"top tension \(lbf\)\s+847\.336\s+1430\.13\s+607\.01\s+487\s+1487\s+1910",
                    r"top tension \(lbf\)\s+1430\.13\s+847\.336\s+847\.336\s+2552\s+1530\.72\s+134"),
               files=("figs/fig5-history.png", "figs/fig5-plan.png"), slow=True),
    "towline simulate --stepper implicit -n 100":
        Expect(out=("100 segments", "implicit", "status: converged", TURN_SETTLED)),
    "towline simulate --preset fig9-noonan --stepper implicit --json out.json --no-logs":
        Expect(out=("status: converged", TURN_SETTLED), files=("out.json",)),
    SLED: Expect(out=("status: converged", TURN_SETTLED),
                 files=("runs/sled.mcap", "runs/sled.rrd")),
    # stops at max-time before convergence: exit 1, and the checkpoint is written
    CHECKPOINT: Expect(rc=1, out=("reached max_time = 3000 s before leg 1 converged",),
                       files=("ck.npz",)),
    "towline simulate --restart ck.npz": Expect(out=("status: converged",), needs=(CHECKPOINT,)),
    "towline info runs/sled.mcap": Expect(out=("state: finished cleanly", r"samples: \d+"),
                                          needs=(SLED,)),
    # the run's own runs/sled.rrd is never overwritten (issue 14): the rebuild takes the next
    # free name
    "towline replay runs/sled.mcap --no-viewer":
        Expect(out=(r"wrote runs/sled-2\.rrd \(\d+ samples",), files=("runs/sled-2.rrd",),
               needs=(SLED,)),
    "towline export runs/sled.rrd --csv sled.csv --every 10s":
        Expect(out=(r"wrote sled\.csv \(\d+ samples",), files=("sled.csv",), needs=(SLED,)),
    "towline plot runs/sled.mcap --out figs/sled":
        Expect(files=("figs/sled/sled-history.png", "figs/sled/sled-plan.png"), needs=(SLED,)),
    "towline validate --list": Expect(out=("whoi-towed", "fast", "full")),
    "towline validate --case whoi-towed --out report/":
        Expect(out=("whoi-towed", "0 failing"), files=("report/REPORT.md",)),
    "towline validate": Expect(out=("0 failing", "s of wall time"),
                               files=("validation-report/REPORT.md",), slow=True),
    "towline study speed-radius.toml --dry-run": Expect(out=("15 cases, compute = steady",)),
    "towline study speed-radius.toml --out sr.csv": Expect(files=("sr.csv",), slow=True),
}


def test_every_readme_command_is_tested():
    cmds = readme_commands()
    assert len(cmds) >= 15
    missing = [c for c in cmds if c not in COMMANDS]
    assert not missing, f"README commands without a test entry: {missing}"
    stale = [c for c in COMMANDS if c not in cmds]
    assert not stale, f"test entries for commands the README no longer has: {stale}"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """One folder for all the commands (a restart needs its checkpoint, info its log)."""
    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(REPO / "examples", d / "examples")
    for lang, lines in fenced_blocks(README.read_text()):
        if lang == "toml" and lines and lines[0].startswith("# ") and lines[0].endswith(".toml"):
            (d / lines[0][2:].strip()).write_text("\n".join(lines) + "\n")
    assert (d / "speed-radius.toml").exists()
    return {"dir": d, "done": {}}


def _towline() -> list[str]:
    exe = VENV_BIN / "towline"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "towline"]


def run_command(folder, cmd: str) -> subprocess.CompletedProcess:
    """Run a README command once in the shared folder (its prerequisites first)."""
    if cmd in folder["done"]:
        return folder["done"][cmd]
    for pre in COMMANDS[cmd].needs:
        p = run_command(folder, pre)
        assert p.returncode == COMMANDS[pre].rc, (pre, p.stdout[-2000:], p.stderr[-2000:])
    env = dict(os.environ, CI="1", MPLBACKEND="Agg", TOWLINE_NO_VIEWER="1")
    argv = _towline() + shlex.split(cmd)[1:]
    p = subprocess.run(argv, cwd=folder["dir"], env=env, capture_output=True, text=True,
                       timeout=900)
    folder["done"][cmd] = p
    return p


def _params():
    for cmd, e in COMMANDS.items():
        yield pytest.param(cmd, marks=[pytest.mark.slow] if e.slow else [], id=cmd[8:] or cmd)


@pytest.mark.parametrize("cmd", list(_params()))
def test_readme_command(folder, cmd):
    e = COMMANDS[cmd]
    p = run_command(folder, cmd)
    text = p.stdout + p.stderr
    assert p.returncode == e.rc, (cmd, p.stdout[-3000:], p.stderr[-3000:])
    assert "Traceback" not in p.stderr
    for s in e.out:
        assert re.search(s, text), (cmd, s, text[-3000:])
    for s in e.absent:
        assert not re.search(s, text), (cmd, s, text[-3000:])
    for f in e.files:
        assert (folder["dir"] / f).exists(), (cmd, f)
