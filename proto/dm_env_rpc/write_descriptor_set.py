"""Writes the FileDescriptorSet of dm_env_rpc.proto and its imports, read from
the installed dm-env-rpc package (its wheel ships no .proto files, only the
descriptors embedded in dm_env_rpc/v1/dm_env_rpc_pb2.py; google/rpc/status
comes from googleapis-common-protos, google/protobuf/* from protobuf).

    python write_descriptor_set.py OUT.pb        # the set, imports first
    python write_descriptor_set.py --sources     # the module files it reads
"""
import sys

from google.protobuf import descriptor_pb2
from dm_env_rpc.v1 import dm_env_rpc_pb2


def files_in_import_order(root):
    """`root` and every file it imports, each after its own imports."""
    ordered, seen = [], set()

    def visit(file):
        if file.name in seen:
            return
        seen.add(file.name)
        for dependency in file.dependencies:
            visit(dependency)
        ordered.append(file)

    visit(root)
    return ordered


def main(argv):
    if argv[1:] == ["--sources"]:
        import google.rpc.status_pb2
        for module in (dm_env_rpc_pb2, google.rpc.status_pb2):
            print(module.__file__)
        return 0
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    descriptor_set = descriptor_pb2.FileDescriptorSet()
    for file in files_in_import_order(dm_env_rpc_pb2.DESCRIPTOR):
        proto = descriptor_set.file.add()
        file.CopyToProto(proto)
        # protoc 3.21 (Debian's) knows proto2 and proto3, not editions.
        if proto.syntax not in ("", "proto2", "proto3"):
            print(f"{file.name}: syntax {proto.syntax!r} is newer than protoc 3.21 reads",
                  file=sys.stderr)
            return 1
    with open(argv[1], "wb") as out:
        out.write(descriptor_set.SerializeToString())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
