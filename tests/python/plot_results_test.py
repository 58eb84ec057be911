"""tools/experiments/plot_results.py on synthetic run folders: the committed layout
(slim_runs.py's gzipped files), a folder where every start diverged, the rank test."""
import gzip
import importlib.util
import json
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
HEADER = ("episode,return,average,steps,wall_s,sigma,diverged,seed,alpha0_deg,mach0,h0_m,"
          "mean_K_DC,mean_K_A,mean_K_I,mean_K_g")


def load_module(name):
    spec = importlib.util.spec_from_file_location(name, REPO / "tools" / "experiments" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


plot_results = load_module("plot_results")
slim_runs = load_module("slim_runs")


def write_run(directory, returns, diverged):
    """A run_results.sh run folder: 40 training episodes, a 4-start evaluation of both actors."""
    directory.mkdir(parents=True)
    (directory / "command.txt").write_text("== synthetic\n")
    (directory / "config.yaml").write_text("name: synthetic\n")
    rows = [HEADER] + [f"{k},-20,-20,200,0.1,0.05,0,{k},0,3,10000,1.2,0.01,5,-0.25" for k in range(1, 41)]
    (directory / "episodes.csv").write_text("\n".join(rows) + "\n")
    (directory / "summary.json").write_text(json.dumps({
        "best_return": -1.0, "best_episode": 7, "final_average": -20.0, "episodes_diverged": 0,
        "wall_s": 1.0, "updates": 10, "env_steps": 8000, "time_s": {"update": 0.5}}))
    episodes = [{"seed": 1000000 + i, "alpha0_deg": 0.0, "mach0": 2.0 + i, "h0_m": 12000.0 - 2000 * i,
                 "return": r, "terminated": diverged, "stable": not diverged,
                 "final_error_pct": None if diverged else 5.0, "peak_abs_delta_rad": 0.1,
                 "rise_time_s": None} for i, r in enumerate(returns)]
    stat = None if diverged else sum(returns) / len(returns)
    report = {"median_return": sorted(returns)[len(returns) // 2], "fraction_stable": 0.0 if diverged else 1.0,
              "diverged": len(returns) if diverged else 0, "episodes": len(returns), "decision_interval": 1,
              "metrics": {"episode_return": {"mean": stat, "median": stat, "p10": stat, "p90": stat,
                                             "worst": stat}},
              "per_episode": episodes}
    for which in ("final", "best"):
        (directory / f"eval_{which}.json").write_text(json.dumps(report))


def test_complete_separation_of_five_against_five_is_two_in_252():
    u, p = plot_results.rank_test([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
    assert u == 0 and p == pytest.approx(2 / 252)
    u, p = plot_results.rank_test([1, 2, 3, 4, 5], [1, 2, 3, 4, 5])
    assert u == 12.5 and p == 1.0


def test_committed_folders_with_every_start_diverged(tmp_path):
    raw, committed = tmp_path / "raw", tmp_path / "committed"
    for s in (1, 2):
        write_run(raw / "aeropilot" / f"seed{s}", [-12.0, -13.0, -11.0, -14.0], diverged=False)
        write_run(raw / "aeropilot_no_normalisation" / f"seed{s}", [-2000.0] * 4, diverged=True)
    for name in ("aeropilot", "aeropilot_no_normalisation"):
        for s in (1, 2):
            slim_runs.slim_run(raw / name / f"seed{s}", committed / name / f"seed{s}", keep_actor=False)
    run = committed / "aeropilot_no_normalisation" / "seed1"
    assert sorted(p.name for p in run.iterdir()) == [
        "command.txt", "config.yaml", "episodes.csv.gz", "eval_best.json", "eval_final.json",
        "eval_final_episodes.json.gz", "summary.json"]
    assert "per_episode" not in json.loads((run / "eval_final.json").read_text())
    assert len(json.loads(gzip.decompress((run / "eval_final_episodes.json.gz").read_bytes()))) == 4

    summary = tmp_path / "summary.json"
    plot_results.main(["plot_results.py", str(committed), str(tmp_path / "fig"), str(summary)])
    text = summary.read_text()
    assert "NaN" not in text and "Infinity" not in text
    numbers = json.loads(text)
    broken = numbers["runs"]["aeropilot_no_normalisation/final"]
    assert broken["mean_return_not_diverged"] == [None, None]
    assert broken["diverged"] == [4, 4] and broken["fraction_tracking"] == [0.0, 0.0]
    good = numbers["runs"]["aeropilot/final"]
    assert good["fraction_tracking"] == [1.0, 1.0] and good["median_return"] == [-12.0, -12.0]
    assert numbers["comparisons"]["aeropilot_no_normalisation"]["below_every_reference_seed"]
    assert (tmp_path / "fig" / "results_default_recipe.png").stat().st_size > 0
