"""The same seed gives the same policy on any host of the build's numeric level.

A short default-recipe run (updates included) through a real env server must
write a final actor whose bytes hash to the digest committed here. The digest
was made on one x86-64-v3 host (CMakeLists.txt: -march=x86-64-v3,
-ffp-contract=off); another host of that level, or a rebuild, must give the
same bytes. When the numerics change on purpose (recipe, network code, sim),
the digest changes with them: update it in the same commit and say why.

    reproducible_run_test.py BIN_DIR SOURCE_DIR
"""
import hashlib
import pathlib
import subprocess
import sys
import tempfile
import unittest

BIN = pathlib.Path(sys.argv[1])
SOURCE = pathlib.Path(sys.argv[2])
# 40 episodes of 200 steps, 8 per stream, 3000 warm-up steps: about 5000
# updates of actor and critic after a critic-only phase, a few seconds.
RUN = ["--config", str(SOURCE / "trainer/configs/aeropilot.yaml"), "--seed", "7",
       "--episodes", "40", "--episodes-per-worker", "8", "--quiet", "--log-level", "warn",
       "--set", "agent.warmup_steps=3000", "--set", "agent.critic_warmup_updates=1000"]
FINAL_ACTOR_SHA256 = "26540735f210db750c53e544b5fd4351ea4b96b4c6250a7a6c00c41f8d2e4897"


class ReproducibleRun(unittest.TestCase):
    def test_final_actor_bytes_match_the_committed_digest(self):
        server = subprocess.Popen([str(BIN / "aeropilot-env-server"), "--address", "127.0.0.1:0",
                                   "--threads", "1"], stdout=subprocess.PIPE, text=True)
        try:
            line = server.stdout.readline().split()
            self.assertEqual(line[:2], ["listening", "on"], line)
            with tempfile.TemporaryDirectory() as out:
                r = subprocess.run([str(BIN / "aeropilot-train"), *RUN, "--target", line[2],
                                    "--out", out], capture_output=True, text=True, timeout=240)
                self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
                digest = hashlib.sha256((pathlib.Path(out) / "final_actor.apck").read_bytes()).hexdigest()
                self.assertEqual(digest, FINAL_ACTOR_SHA256,
                                 "the final actor's bytes changed: a numerics change (or a host "
                                 "below the build's level) — see this file's docstring")
        finally:
            server.terminate()
            server.wait(30)
            server.stdout.close()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
