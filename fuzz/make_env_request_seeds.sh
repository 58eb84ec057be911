#!/usr/bin/env bash
# Regenerates fuzz/corpus/env_request_fuzzer/ from the text-format requests
# below: each seed is one or more frames [kind][u16 length][serialized
# message] (see env_request_fuzzer.cc). Needs protoc (protobuf-compiler).
set -euo pipefail
cd "$(dirname "$0")/.."
out=fuzz/corpus/env_request_fuzzer
mkdir -p "$out"

# frame KIND MESSAGE_TYPE TEXT: one frame on stdout.
frame() {
  local bytes
  bytes="$(mktemp)"
  printf '%s' "$3" | protoc --encode="aeropilot.v1.$2" -I proto proto/aeropilot/v1/env.proto >"$bytes"
  /usr/bin/python3 -c 'import sys, struct; d = open(sys.argv[2], "rb").read(); sys.stdout.buffer.write(struct.pack("<BH", int(sys.argv[1]), len(d)) + d)' "$1" "$bytes"
  rm -f "$bytes"
}

reset_two='reset { episodes { options { seed: 7 alpha0_deg: 5 mach0: 3 h0_m: 10000 } } episodes { options { action_mode: ACTION_MODE_FIN substeps: 2 max_steps: 3 } } }'
step_one='step { steps { episode_id: 1 action: [1.2, 0.01, 5, -0.25] } }'
{ frame 0 SessionRequest "request_id: 1 $reset_two"; frame 0 SessionRequest "request_id: 2 $step_one";
  frame 0 SessionRequest 'request_id: 3 close { episode_ids: [1, 2, 99] }'; } >"$out/session_reset_step_close"
frame 0 SessionRequest 'request_id: 9 spec {}' >"$out/session_spec"
frame 0 SessionRequest 'request_id: 4 reset { episodes { options { alpha0_deg: nan mach0: inf substeps: 0 aero_scale: [1, 1] } } }' >"$out/session_bad_options"
frame 0 SessionRequest 'step { steps { episode_id: 1 action: [nan, 0, 0, 0] } steps { episode_id: 1 action: [1] } }' >"$out/session_bad_step"
{ frame 1 ResetRequest 'episodes { options { seed: 3 aero_scale: [1, 1, 1, 1, 1, 1, 1, 1, 1] } } episodes {}';
  frame 2 StepRequest 'steps { episode_id: 1 action: [3, 0.05, 100, -2] }';
  frame 3 CloseRequest 'episode_ids: [1, 1]'; } >"$out/unary_reset_step_close"
frame 2 StepRequest 'steps { episode_id: 12345 action: [1, 1, 1, 1] }' >"$out/unary_unknown_id"
ls -l "$out"
