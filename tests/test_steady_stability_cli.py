"""`towline steady` reports the stability of each solution (the lumped model's eigenvalues,
lumped/equilibrium.py): text and --json, --stability N, --no-stability, bad N."""

import json


from towline.cli import main

# tests/test_equilibrium_stability.py's whirl: 100 m chain, 10 kg end mass, 1.05 x its first
# critical speed (0.36244 rad/s) on a 0.5 m circle in a thin fluid: three solutions
WHIRL = """
name = "whirl"
[fluid]
preset = "custom"
density = 0.01
viscosity = 1.8e-5
[cable]
length = "100m"
diameter = "10mm"
mass_per_length = "1kg/m"
normal_drag = "constant"
cd_normal = 1.2
tangential_drag = "diameter"
ct = 0.0
EA = 1e7
[body]
shape = "general"
mass = "10kg"
[tow]
speed = 0.19028334
turn_radius = "0.5m"
turn = "port"
"""


def test_default_run_reports_stability(capsys):
    assert main(["steady"]) == 0
    out = capsys.readouterr().out
    assert "stability (eigenvalues of the lumped model, N = 40" in out
    assert " 1 stable " in out


def test_whirl_json_three_solutions_stable_unstable_stable(tmp_path, capsys):
    p = tmp_path / "whirl.toml"
    p.write_text(WHIRL)
    assert main(["steady", "--scenario", str(p), "--json", "--stability", "20"]) == 0
    d = json.loads(capsys.readouterr().out)
    st = [s["stability"] for s in d["solutions"]]
    assert [s["verdict"] for s in st] == ["stable", "unstable", "stable"]
    assert all(s["n_segments"] == 20 for s in st)
    # the unstable whirl's growth: one real eigenvalue ~9.4e-3 1/s (e-fold in ~106 s)
    assert st[1]["leading"][1] == 0.0 and 50 < st[1]["growth_time"] < 200


def test_no_stability_and_bad_n(capsys):
    assert main(["steady", "--json", "--no-stability"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "stability" not in d["solutions"][0]
    assert main(["steady", "--stability", "1"]) == 2
    err = capsys.readouterr().err
    assert "--stability" in err and len(err.strip().splitlines()) == 1
