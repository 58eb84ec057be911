"""tools/experiments/distill_table.py on committed actors: the table is the ensemble's mean in u,
and --certified distils only the actors whose certification says so."""
import csv
import json
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from aeropilot import Policy

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tools" / "experiments" / "distill_table.py"
ACTORS = [REPO / "docs" / "data" / "runs" / "aeropilot" / f"seed{s}" / "final_actor.apck" for s in (1, 2)]


def distil(out, actors, *flags):
    return subprocess.run([sys.executable, str(SCRIPT), str(out), *map(str, actors), "--count", "50", *flags],
                          capture_output=True, text=True, env={"PYTHONPATH": str(REPO / "client" / "python")})


def rows(path):
    with open(path) as f:
        table = list(csv.reader(f))
    return table[0], np.array([[float(x) for x in r] for r in table[1:]])


def test_the_table_is_the_mean_normalised_action_of_the_actors(tmp_path):
    done = distil(tmp_path / "t.csv", ACTORS)
    assert done.returncode == 0, done.stderr
    header, t = rows(tmp_path / "t.csv")
    assert header == ["alpha0_deg", "mach0", "h0_m", "K_DC", "K_A", "K_I", "K_g"]
    assert t.shape == (50, 7)
    p1, p2 = (Policy.load(a) for a in ACTORS)
    obs = np.column_stack([np.radians(t[:, 0]), t[:, 1], t[:, 2]])
    u = 0.5 * (p1.squashed(obs).astype(np.float64) + p2.squashed(obs).astype(np.float64))
    np.testing.assert_allclose(t[:, 3:], p1.unsquash(u), rtol=1e-12)
    # The mean of u is not the mean of the gains (the map is logarithmic): the two actors differ,
    # so the arithmetic mean of their gains is measurably another table.
    arithmetic = 0.5 * (p1.act(obs) + p2.act(obs))
    assert np.max(np.abs(t[:, 3:] / arithmetic - 1)) > 1e-4


def test_one_actor_distils_to_its_own_gains(tmp_path):
    assert distil(tmp_path / "t.csv", ACTORS[:1]).returncode == 0
    _, t = rows(tmp_path / "t.csv")
    p = Policy.load(ACTORS[0])
    obs = np.column_stack([np.radians(t[:, 0]), t[:, 1], t[:, 2]])
    np.testing.assert_allclose(t[:, 3:], p.act(obs), rtol=1e-6)


def certification(directory, verdicts):
    directory.mkdir()
    for seed, certified in verdicts.items():
        (directory / f"aeropilot_seed{seed}_final.json").write_text(
            json.dumps({"verdict": {"certified": certified}}))
    return directory


def test_certified_leaves_out_the_uncertified_and_names_them(tmp_path):
    cert = certification(tmp_path / "cert", {1: True, 2: False})
    done = distil(tmp_path / "t.csv", ACTORS, "--certified", str(cert))
    assert done.returncode == 0, done.stderr
    assert "seed2/final_actor.apck: not certified" in done.stdout
    assert distil(tmp_path / "one.csv", ACTORS[:1]).returncode == 0
    assert (tmp_path / "t.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


@pytest.mark.parametrize("verdicts,why", [({1: False, 2: False}, "no certified actor"),
                                          ({1: True}, "no certification")])
def test_certified_refuses_when_nothing_or_no_record_is_there(tmp_path, verdicts, why):
    cert = certification(tmp_path / "cert", verdicts)
    done = distil(tmp_path / "t.csv", ACTORS, "--certified", str(cert))
    assert done.returncode != 0 and why in done.stderr, done.stderr
    assert not (tmp_path / "t.csv").exists()
