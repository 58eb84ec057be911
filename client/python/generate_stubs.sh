#!/bin/sh
# Generates the Python protobuf/gRPC modules of proto/aeropilot/v1/*.proto into
# client/python/aeropilot/_proto/ (git-ignored). The build runs this too; run it
# by hand to use the package without CMake:  sh client/python/generate_stubs.sh
#
# The generated code imports its siblings as `aeropilot.v1.<name>_pb2`; the
# package's __init__.py adds _proto/aeropilot to its __path__ so that those
# imports resolve inside the package without rewriting generated files.
#
# Environment: PROTOC (default: protoc on PATH), GRPC_PYTHON_PLUGIN (default:
# grpc_python_plugin on PATH), PROTO_DIR (default: the repository's proto/).
set -eu

here=$(cd "$(dirname "$0")" && pwd)
proto_dir=${PROTO_DIR:-$here/../../proto}
protoc=${PROTOC:-$(command -v protoc || true)}
plugin=${GRPC_PYTHON_PLUGIN:-$(command -v grpc_python_plugin || true)}
out=$here/aeropilot/_proto

if [ -z "$protoc" ]; then
  echo "generate_stubs.sh: protoc not found (apt-get install protobuf-compiler)" >&2
  exit 1
fi
if [ -z "$plugin" ]; then
  echo "generate_stubs.sh: grpc_python_plugin not found (apt-get install protobuf-compiler-grpc)" >&2
  exit 1
fi

# Build into a scratch directory, then rename file by file: every module is
# replaced atomically, so concurrent builds (several build dirs share this
# source tree) and running tests never see a half-written module.
mkdir -p "$here/aeropilot"
tmp=$(mktemp -d "$here/aeropilot/._proto.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$protoc" -I "$proto_dir" \
  --python_out="$tmp" \
  --grpc_python_out="$tmp" \
  --plugin=protoc-gen-grpc_python="$plugin" \
  "$proto_dir"/aeropilot/v1/*.proto
: > "$tmp/aeropilot/v1/__init__.py"
mkdir -p "$out/aeropilot/v1"
# Modules of .proto files that no longer exist go.
for old in "$out"/aeropilot/v1/*.py; do
  [ -e "$old" ] || continue
  [ -e "$tmp/aeropilot/v1/$(basename "$old")" ] || rm -f "$old"
done
for new in "$tmp"/aeropilot/v1/*.py; do
  mv -f "$new" "$out/aeropilot/v1/"
done
