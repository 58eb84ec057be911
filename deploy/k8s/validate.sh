#!/usr/bin/env bash
# deploy/k8s against Kubernetes' own types: the Go validator's tests (known-bad
# manifests must be rejected with the right message), then the validator on
# deploy/k8s. The first run on a machine downloads the pinned modules
# (go.sum) from the Go module proxy into the module cache and compiles them;
# later runs use the caches.
#
# Usage: deploy/k8s/validate.sh       GO=/path/to/go picks the go command.
# Exit 0 valid, 1 otherwise; a missing go command is a failure, not a skip.
set -euo pipefail
cd "$(dirname "$0")/validate"

# /usr/local/go is where the Go distribution installs (on PATH or not).
GO=${GO:-$(command -v go || command -v /usr/local/go/bin/go || true)}
if [[ -z $GO ]]; then
  echo "deploy/k8s/validate.sh: no go command on PATH (Go 1.26 or newer is needed; GO=/path/to/go" \
       "names one): the manifests are NOT validated" >&2
  exit 1
fi
# Never rewrite go.mod/go.sum here, and build with this machine's Go. No cgo
# (nothing here needs it, and no C compiler is then needed); no vet of every
# dependency on a cold cache (run `go vet ./...` when changing the code).
export GOFLAGS="${GOFLAGS:+$GOFLAGS }-mod=readonly" GOTOOLCHAIN=local CGO_ENABLED=0

"$GO" test -count=1 -vet=off ./...
"$GO" run . ..
