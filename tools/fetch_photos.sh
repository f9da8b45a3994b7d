#!/usr/bin/env bash
# Fetches the real photographs the photo tests use (tests/tests/photos.rs)
# from Debian packages, without installing them: `apt-get download` and
# `dpkg-deb -x` into a temporary folder, then the few JPEGs are copied into
# DEST (default target/photos). The package, path and licence of each photo
# are listed in tests/photos/README.md. Nothing is installed; if the package
# lists are missing, `apt-get update` is run once (as root only).
#
# Usage: tools/fetch_photos.sh [DEST]
# Exit status: 0 when every photo is in DEST, 1 otherwise (the tests then say
# SKIPPED for the missing ones).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="${1:-$root/target/photos}"
mkdir -p "$dest"

# name | package | path inside the package
photos=(
  "apron_snow.jpg|kphotoalbum|usr/share/kphotoalbum/demo/snow.jpg"
  "rime_road.jpg|lifeograph|usr/share/net.sourceforge.Lifeograph/backgrounds/snow.jpg"
  "fog_forest.jpg|lifeograph|usr/share/net.sourceforge.Lifeograph/backgrounds/fog.jpg"
  "kite_sky.jpg|plasma-workspace-wallpapers|usr/share/wallpapers/Kite/contents/images/640x480.jpg"
  "forest_path.jpg|plasma-workspace-wallpapers|usr/share/wallpapers/Path/contents/images/640x480.jpg"
  "picos_mountains.jpg|lomiri-wallpapers-16.04|usr/share/backgrounds/picosdeeuropa_by_Aitzol_Berasategi.jpg"
  "drift_slope.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow7.jpg"
  "aletsch_plateau.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow8.jpg"
  "iceberg_lagoon.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow9.jpg"
  "spruce_fog.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow11-sfiera.jpg"
  "alpine_valley.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow1.jpg"
  "glacier_front.jpg|endless-sky-data|usr/share/games/endless-sky/images/land/snow5.jpg"
)

missing=()
for p in "${photos[@]}"; do
  IFS='|' read -r name pkg path <<<"$p"
  [[ -s "$dest/$name" ]] || missing+=("$pkg")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "fetch_photos: all ${#photos[@]} photos already in $dest"
  exit 0
fi
pkgs=$(printf '%s\n' "${missing[@]}" | sort -u)

if ! command -v apt-get >/dev/null || ! command -v dpkg-deb >/dev/null; then
  echo "fetch_photos: apt-get/dpkg-deb not available; photos not fetched" >&2
  exit 1
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
download() {
  (cd "$work" && apt-get download $pkgs) >"$work/apt.log" 2>&1
}
if ! download; then
  if [[ $(id -u) -eq 0 ]]; then
    echo "fetch_photos: apt-get download failed; running apt-get update once" >&2
    apt-get update -qq >"$work/update.log" 2>&1 || true
    download || { cat "$work/apt.log" >&2; echo "fetch_photos: packages unreachable" >&2; exit 1; }
  else
    cat "$work/apt.log" >&2
    echo "fetch_photos: packages unreachable (not root, no apt-get update)" >&2
    exit 1
  fi
fi
for deb in "$work"/*.deb; do
  dpkg-deb -x "$deb" "$work/x" || { echo "fetch_photos: cannot unpack $deb" >&2; exit 1; }
done
status=0
for p in "${photos[@]}"; do
  IFS='|' read -r name pkg path <<<"$p"
  [[ -s "$dest/$name" ]] && continue
  if [[ -s "$work/x/$path" ]]; then
    cp "$work/x/$path" "$dest/$name"
  else
    echo "fetch_photos: $pkg has no $path" >&2
    status=1
  fi
done
echo "fetch_photos: $(ls "$dest" | wc -l) photos in $dest"
exit $status
