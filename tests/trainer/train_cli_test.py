"""aeropilot-train's command line, run as a user runs it: every usage error
exits 2 with one line naming the flag or field; a new run refuses a
non-empty --out unless --resume or --force.

    train_cli_test.py BIN_DIR SOURCE_DIR
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import unittest

BIN = pathlib.Path(sys.argv[1])
SOURCE = pathlib.Path(sys.argv[2])
CONFIG = str(SOURCE / "trainer/configs/aeropilot.yaml")
SMALL = ["--episodes", "4", "--max-steps", "20", "--episodes-per-worker", "4", "--quiet",
         "--log-level", "warn", "--set", "agent.warmup_steps=16", "--set", "agent.action_repeat=10"]


class Server:
    def __enter__(self):
        self.process = subprocess.Popen([str(BIN / "aeropilot-env-server"), "--address", "127.0.0.1:0",
                                         "--threads", "1"], stdout=subprocess.PIPE, text=True)
        line = self.process.stdout.readline().split()
        assert line[:2] == ["listening", "on"], line
        self.address = line[2]
        return self

    def __exit__(self, *exc):
        self.process.terminate()
        self.process.wait(30)
        self.process.stdout.close()


def train(*args, timeout=120):
    """(exit code, stderr); the log lines (spdlog, on stdout) in train.log_."""
    r = subprocess.run([str(BIN / "aeropilot-train"), *args], capture_output=True, text=True,
                       timeout=timeout)
    train.log_ = r.stdout
    return r.returncode, r.stderr.strip()


def read(path):
    with open(path) as f:
        return f.read()


class UsageErrors(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="aeropilot_cli_")
        self.out = os.path.join(self.dir, "run")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def assertUsage(self, result, *words):
        code, err = result
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.splitlines()), 1, err)  # one line
        for w in words:
            self.assertIn(w, err)

    def test_bad_flags_and_values_name_the_flag_or_field(self):
        self.assertUsage(train("--bogus"), "--bogus")
        self.assertUsage(train("--config", CONFIG, "--out", self.out, "--episodes", "many"),
                         "episodes: cannot read 'many'")
        self.assertUsage(train("--config", CONFIG, "--out", self.out, "--gamma", "2"),
                         "agent.gamma: 2 is outside")
        self.assertUsage(train("--config", CONFIG, "--out", self.out, "--set", "agent.gama=1"),
                         "agent.gama: unknown entry")
        self.assertUsage(train("--config", CONFIG, "--out", self.out, "--set", "nonsense"), "--set")
        self.assertUsage(train("--config", CONFIG, "--out", self.out, "--log-level", "loud"), "--log-level")
        self.assertUsage(train("--out", self.out), "--config")
        self.assertUsage(train("--config", CONFIG), "--out")
        self.assertUsage(train("--config", "/nonexistent.yaml", "--out", self.out),
                         "--config", "/nonexistent.yaml")
        self.assertUsage(train("--resume", self.out, "--force"), "--force")
        self.assertFalse(os.path.exists(self.out))

    def test_a_config_the_server_rejects_is_named_in_the_servers_words(self):
        with Server() as server:
            self.assertUsage(train("--config", CONFIG, "--out", self.out, "--target", server.address,
                                   "--initial", "fixed", "--mach0", "12", *SMALL),
                             "env.mach0:", "mach0: 12 is outside [2, 4]")
            self.assertUsage(train("--config", CONFIG, "--out", self.out, "--target", server.address,
                                   "--set", "divergence.alpha_max_deg=0", *SMALL),
                             "divergence.alpha_max_deg:", "alpha_limit_deg: 0 is outside")
        self.assertFalse(os.path.exists(os.path.join(self.out, "episodes.csv")))

    def test_a_pretraining_table_is_read_before_anything_is_written(self):
        table = os.path.join(self.dir, "table.csv")
        with open(table, "w") as f:
            f.write("alpha0_deg,mach0,h0_m,K_DC,K_A,K_I,K_g\n1,3,9000,1.1,0.01,6,-0.3\nbad row\n")
        with Server() as server:
            args = ["--config", CONFIG, "--out", self.out, "--target", server.address, *SMALL]
            self.assertUsage(train(*args, "--set", "network.pretrain_table=" + table),
                             "network.pretrain_table:", table + ":3: need 7 finite numbers")
            self.assertUsage(train(*args, "--set", "network.pretrain_table=/nonexistent/t.csv"),
                             "network.pretrain_table: cannot read '/nonexistent/t.csv'")
            self.assertFalse(os.path.exists(os.path.join(self.out, "episodes.csv")))
            with open(table, "w") as f:
                f.write("alpha0_deg,mach0,h0_m,K_DC,K_A,K_I,K_g\n1,3,9000,1.1,0.01,6,-0.3\n")
            # The log says the fit ran (its rms error); the run then trains as usual.
            info = [("info" if a == "warn" else a) for a in args]
            self.assertEqual(train(*info, "--set", "network.pretrain_table=" + table)[0], 0)
            self.assertIn("actor pre-trained on 1 rows", train.log_)

    def test_a_non_empty_out_needs_resume_or_force(self):
        with Server() as server:
            args = ["--config", CONFIG, "--out", self.out, "--target", server.address, *SMALL]
            self.assertEqual(train(*args)[0], 0)
            rows = read(os.path.join(self.out, "episodes.csv"))
            self.assertUsage(train(*args), "--out", "not empty", "--resume", "--force")
            self.assertEqual(read(os.path.join(self.out, "episodes.csv")), rows)  # untouched
            code, err = train(*args, "--force")
            self.assertEqual(code, 0, err)
            self.assertIn("--force: deleted", train.log_)
            self.assertEqual(read(os.path.join(self.out, "episodes.csv")).count("\n"), 5)
            code, err = train("--resume", self.out, "--target", server.address, "--quiet")
            self.assertEqual(code, 0, err)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
