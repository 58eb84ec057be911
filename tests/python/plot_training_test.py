"""python -m aeropilot.plot_training: learning curves from aeropilot-train directories."""
import json

import numpy as np
import pytest

from aeropilot import plot_training

# The header aeropilot-train writes (trainer/trainer.cc WriteCsvHeader), gains mode.
HEADER = ("episode,return,average,steps,wall_s,sigma,diverged,seed,alpha0_deg,mach0,h0_m,"
          "mean_K_DC,mean_K_A,mean_K_I,mean_K_g")


def write_run(directory, episodes, config="paper", seed=1):
    directory.mkdir()
    rng = np.random.default_rng(seed)
    lines = [HEADER]
    for k in range(1, episodes + 1):
        ret = -300.0 * np.exp(-k / 50.0) - 5.0 * rng.random()
        lines.append(f"{k},{ret:.9g},{ret:.9g},200,{0.3 * k:.3f},0.05,0,{k},0,3,10000,"
                     f"1.2,0.01,5,-0.25")
    (directory / "episodes.csv").write_text("\n".join(lines) + "\n")
    (directory / "summary.json").write_text(json.dumps({"config": config, "seed": seed}))


def test_moving_average_is_a_trailing_mean():
    np.testing.assert_allclose(plot_training.moving_average(np.array([1.0, 2, 3, 4, 5]), 2),
                               [1.0, 1.5, 2.5, 3.5, 4.5])


def test_plots_several_runs_to_png(tmp_path):
    import matplotlib.image
    write_run(tmp_path / "paper_s1", 120)
    write_run(tmp_path / "aero_s2", 80, config="aeropilot", seed=2)
    out = tmp_path / "figs" / "curves.png"
    assert plot_training.main([str(tmp_path / "paper_s1"), str(tmp_path / "aero_s2"),
                               "--out", str(out), "--window", "10"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 600 and image.shape[1] > 600  # return panel + 4 gain panels
    run = plot_training.read_run(tmp_path / "aero_s2")
    assert run["label"] == "aero_s2 (aeropilot, seed 2)"
    assert run["actions"] == ["K_DC", "K_A", "K_I", "K_g"]


def test_single_run_defaults_to_a_png_beside_it(tmp_path):
    write_run(tmp_path / "run", 30)
    assert plot_training.main([str(tmp_path / "run")]) == 0
    assert (tmp_path / "run" / "learning_curve.png").is_file()


def test_a_directory_without_episodes_is_named_in_the_error(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert plot_training.main([str(tmp_path / "empty")]) == 2
    assert "empty/episodes.csv" in capsys.readouterr().err
    with pytest.raises(plot_training.RunError, match="return"):
        (tmp_path / "bad").mkdir()
        (tmp_path / "bad" / "episodes.csv").write_text("episode,steps\n1,200\n")
        plot_training.read_run(tmp_path / "bad")
