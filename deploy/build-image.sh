#!/usr/bin/env bash
# Builds the gta1 server image from the repository's Dockerfile (or deploy/Dockerfile.cuda with --cuda):
#
#   deploy/build-image.sh [--cuda] [-t TAG]      # default TAG: gta1:latest, or gta1:cuda with --cuda
#
# With docker where a daemon answers. Otherwise with buildah (the image is then in podman's store: `podman
# run TAG`), and then:
# - base images that cannot be pulled (no registry reachable) are made from Debian's archive with mmdebstrap:
#   debian:trixie-slim, and a stand-in for rust:1-bookworm that carries this machine's Rust toolchain;
# - the crates are fetched on this machine (`cargo fetch --locked`) and mounted into the build, which then
#   needs no crates registry (the Debian and, for --cuda, PyPI packages still come over the network);
# - where CONTAINERS_CONF is unset and runc is installed, a containers.conf choosing runc with explicit
#   ulimits is written and used (crun fails on some hosts: "setrlimit", "cgroups in hybrid mode").
# Environment: GTA1_DEBIAN_MIRROR (default http://deb.debian.org/debian) for the images made here.
set -euo pipefail
cd "$(dirname "$0")/.."

say() { echo "build-image: $*" >&2; }
die() { say "error: $*"; exit 1; }

cuda=0
tag=""
while [ $# -gt 0 ]; do
  case "$1" in
    --cuda) cuda=1 ;;
    -t|--tag) [ $# -ge 2 ] || die "-t needs a tag, e.g. -t gta1:0.1.0"; tag="$2"; shift ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (use --cuda, -t TAG, --help)" ;;
  esac
  shift
done
if [ "$cuda" = 1 ]; then
  file=deploy/Dockerfile.cuda; tag="${tag:-gta1:cuda}"; cache_id=gta1-target-cuda
else
  file=Dockerfile; tag="${tag:-gta1:latest}"; cache_id=gta1-target-cpu
fi

# A docker that is podman in disguise (podman-docker) takes the podman path below.
if command -v docker >/dev/null 2>&1 && docker info >/dev/null 2>&1 \
    && ! docker version 2>/dev/null | grep -qi podman; then
  say "building $file as $tag with docker"
  exec docker build -f "$file" -t "$tag" .
fi

for tool in buildah podman; do
  command -v "$tool" >/dev/null 2>&1 || die "no docker daemon answers and $tool is not installed: install \
docker, or podman and buildah (Debian: apt-get install podman buildah runc mmdebstrap)"
done

if [ -z "${CONTAINERS_CONF:-}" ] && command -v runc >/dev/null 2>&1; then
  export CONTAINERS_CONF="${TMPDIR:-/tmp}/gta1-containers.conf"
  cat > "$CONTAINERS_CONF" <<'CONF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]
[engine]
runtime = "runc"
CONF
  say "using runc ($CONTAINERS_CONF); export CONTAINERS_CONF=$CONTAINERS_CONF for podman run as well"
fi

mirror="${GTA1_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
# Smaller images, as Debian's own slim ones: no manuals, translations or docs beyond the copyrights.
slim=(--dpkgopt='path-exclude=/usr/share/man/*' --dpkgopt='path-exclude=/usr/share/locale/*'
      --dpkgopt='path-exclude=/usr/share/doc/*' --dpkgopt='path-include=/usr/share/doc/*/copyright')

# The root file system goes to a file first: a failed mmdebstrap must not leave an empty image behind.
work="$(mktemp -d "${TMPDIR:-/tmp}/gta1-build-image.XXXXXX")"
trap 'rm -rf "$work"' EXIT

make_debian_slim() {
  say "no registry answered for debian:trixie-slim: making it from Debian's archive ($mirror) with mmdebstrap"
  mmdebstrap --quiet --variant=minbase "${slim[@]}" trixie "$work/root.tar" "$mirror"
  podman import --change 'CMD ["bash"]' "$work/root.tar" docker.io/library/debian:trixie-slim >/dev/null
  rm -f "$work/root.tar"
}

make_rust_bookworm() {
  local sysroot version
  sysroot="$(rustc --print sysroot)" || die "rust:1-bookworm cannot be pulled and no Rust toolchain is here to \
make a stand-in from: install Rust (rustup), or make the image reachable"
  version="$(rustc --version)"
  say "no registry answered for rust:1-bookworm: making a stand-in from Debian bookworm ($mirror) and this \
machine's toolchain ($version)"
  # This machine's own certificate authorities (a TLS-inspecting proxy's, say) go into the builder too, so
  # that pip and curl inside the build trust what they trust here.
  local trust='true'
  if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
    trust='cp /usr/local/share/ca-certificates/*.crt "$1/usr/local/share/ca-certificates/" && chroot "$1" update-ca-certificates >/dev/null'
    say "adding this machine's certificate authorities (/usr/local/share/ca-certificates) to the stand-in"
  fi
  mmdebstrap --quiet --variant=minbase "${slim[@]}" \
    --include=ca-certificates,curl,git,gcc,g++,libc6-dev,make,pkg-config,python3,python3-venv \
    --customize-hook="mkdir -p \"\$1/usr/local/rust\" && cp -a '$sysroot/bin' '$sysroot/lib' \"\$1/usr/local/rust/\"" \
    --customize-hook="$trust" \
    bookworm "$work/root.tar" "$mirror"
  podman import \
        --change 'ENV PATH=/usr/local/cargo/bin:/usr/local/rust/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'ENV CARGO_HOME=/usr/local/cargo' \
        --change 'ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt' \
        --change "LABEL gta1.stand-in=\"$version\"" \
        --change 'CMD ["bash"]' "$work/root.tar" docker.io/library/rust:1-bookworm >/dev/null
  rm -f "$work/root.tar"
}

for base in $(sed -n 's/^FROM[[:space:]]\{1,\}\([^[:space:]]\{1,\}\).*/\1/p' "$file" | sort -u); do
  full="docker.io/library/$base"
  if podman image exists "$full"; then continue; fi
  if timeout 120 podman pull --quiet "$full" >/dev/null 2>&1; then say "pulled $full"; continue; fi
  command -v mmdebstrap >/dev/null 2>&1 || die "$full cannot be pulled and mmdebstrap is not installed to make \
it (Debian: apt-get install mmdebstrap)"
  case "$base" in
    debian:trixie-slim) make_debian_slim ;;
    rust:1-bookworm) make_rust_bookworm ;;
    *) die "$full cannot be pulled and this script knows no way to make it" ;;
  esac
done

registry="${CARGO_HOME:-$HOME/.cargo}/registry"
say "fetching the crates here (cargo fetch --locked) for an offline build"
cargo fetch --locked --quiet
start=$(date +%s)
say "building $file as $tag with buildah (build cache: $cache_id)"
buildah bud --quiet --format docker --layers --network host -f "$file" -t "$tag" \
  --volume "$registry:/usr/local/cargo/registry" --build-arg CARGO_NET_OFFLINE=true .
size=$(podman image inspect --format '{{.Size}}' "$tag")
say "built $tag in $(( $(date +%s) - start )) s: $(( size / 1000000 )) MB"
