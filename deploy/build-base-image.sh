#!/usr/bin/env bash
# Builds and tags a local `debian:bookworm-slim` equivalent with debootstrap,
# for machines that cannot reach a container registry.
#
# The Debian mirror is read from this machine's apt configuration at run time
# (so the script works behind whatever mirror or proxy apt is set up to use);
# MIRROR=... overrides it. The result is a minimal bookworm (variant=minbase)
# with the apt caches, docs and man pages removed, like the official slim image.
#
# Usage: deploy/build-base-image.sh [--force]
#   --force   rebuild even if the tag already exists
# Env: IMAGE (default debian:bookworm-slim), SUITE (default bookworm),
#      MIRROR (default: from apt), WORKDIR (default: a fresh mktemp -d).
set -euo pipefail

IMAGE=${IMAGE:-debian:bookworm-slim}
SUITE=${SUITE:-bookworm}
FORCE=0
[[ ${1:-} == --force ]] && FORCE=1

log() { printf '[build-base-image] %s\n' "$*" >&2; }

if [[ $FORCE == 0 ]] && docker image inspect "$IMAGE" >/dev/null 2>&1; then
  log "$IMAGE already present; nothing to do (use --force to rebuild)"
  exit 0
fi

for tool in debootstrap apt-get docker tar; do
  command -v "$tool" >/dev/null || { log "missing tool: $tool"; exit 1; }
done

# The mirror apt uses for the main suite (not -security / -updates).
mirror_from_apt() {
  apt-get indextargets --format '$(REPO_URI) $(RELEASE) $(TARGET_OF)' 2>/dev/null |
    awk -v suite="$SUITE" '$2 == suite && $3 == "deb" { print $1; exit }'
}
MIRROR=${MIRROR:-$(mirror_from_apt)}
if [[ -z $MIRROR ]]; then
  log "could not find a '$SUITE' deb source in the apt configuration; set MIRROR=..."
  exit 1
fi
# The security archive apt uses, if any, so the image gets security updates too.
SECURITY_MIRROR=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE) $(TARGET_OF)' 2>/dev/null |
  awk -v suite="$SUITE-security" '$2 == suite && $3 == "deb" { print $1; exit }')
log "mirror: $MIRROR${SECURITY_MIRROR:+ (security: $SECURITY_MIRROR)}"

WORKDIR=${WORKDIR:-$(mktemp -d /tmp/aeropilot-base.XXXXXX)}
ROOTFS=$WORKDIR/rootfs
raw=aeropilot-base-raw:$$
container=aeropilot-base-upgrade-$$
still_mounted() { findmnt -rn -o TARGET | grep -q -- "^$ROOTFS"; }
cleanup() {
  docker rm -f "$container" >/dev/null 2>&1 || true
  docker rmi "$raw" >/dev/null 2>&1 || true
  # Never delete a tree that still has host mounts (debootstrap bind-mounts
  # /dev nodes when it runs inside a container).
  if still_mounted; then log "mounts left under $ROOTFS; not deleting $WORKDIR"; else rm -rf -- "$WORKDIR"; fi
}
trap cleanup EXIT

keyring=/usr/share/keyrings/debian-archive-keyring.gpg
keyring_args=()
[[ -r $keyring ]] && keyring_args=(--keyring="$keyring")

log "debootstrap $SUITE into $ROOTFS (several minutes)"
debootstrap --variant=minbase "${keyring_args[@]}" "$SUITE" "$ROOTFS" "$MIRROR"

# apt sources inside the image: the same archive the image was built from.
{
  echo "deb $MIRROR $SUITE main"
  echo "deb $MIRROR $SUITE-updates main"
  if [[ -n $SECURITY_MIRROR ]]; then echo "deb $SECURITY_MIRROR $SUITE-security main"; fi
} > "$ROOTFS/etc/apt/sources.list"

# Slim: what the official debian:*-slim drops (docs, man pages, locales, caches).
cat > "$ROOTFS/etc/dpkg/dpkg.cfg.d/docker-slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
EOF
cat > "$ROOTFS/etc/apt/apt.conf.d/docker-clean" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
EOF
find "$ROOTFS/usr/share/doc" -mindepth 2 ! -name copyright -delete 2>/dev/null || true
rm -rf "$ROOTFS"/usr/share/man/* "$ROOTFS"/usr/share/info/* \
       "$ROOTFS"/var/lib/apt/lists/* "$ROOTFS"/var/cache/apt/*.bin \
       "$ROOTFS"/var/cache/apt/archives/*.deb "$ROOTFS"/var/log/*.log \
       "$ROOTFS"/tmp/* 2>/dev/null || true
: > "$ROOTFS/etc/hostname"
: > "$ROOTFS/etc/resolv.conf"

# debootstrap must have unmounted everything it bind-mounted into the target;
# refuse to tar (or later delete) a tree that still has host mounts in it.
if still_mounted; then
  log "mounts still active under $ROOTFS; not importing"; exit 1
fi

# Import the raw tree, then bring it up to date with bookworm-updates and
# -security inside a container (Docker provides /dev and /proc, nothing of the
# host gets mounted) and flatten the result to a single layer like the
# official image.
tar --numeric-owner -C "$ROOTFS" -c . | docker import - "$raw" >/dev/null
log "upgrading from -updates/-security"
docker run --name "$container" --network host "$raw" /bin/sh -c \
  'apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get -y -q upgrade && apt-get clean && rm -rf /var/lib/apt/lists/*'

log "importing as $IMAGE"
docker export "$container" |
  docker import --change 'CMD ["bash"]' - "$IMAGE" >/dev/null
docker image inspect "$IMAGE" --format '[build-base-image] {{.RepoTags}} {{.Size}} bytes' >&2
