#!/usr/bin/env bash
# Installs Mesa's CPU Vulkan driver (lavapipe) and the Vulkan loader when no driver is present,
# and on Debian 12 (bookworm) takes lavapipe from bookworm-backports (Mesa 25), which users of
# current distributions have (Ubuntu 24.04, Debian 13 and Fedora ship Mesa 24–25) and which runs
# the network markedly faster than bookworm's own Mesa 22.3. A machine with a real GPU driver and
# no lavapipe is left alone.
#
#   DGOR_SYSTEM_MESA=1   keep the distribution's own Mesa (no backports)
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
have_loader() { ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1'; }
have_icd() { ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1; }
mesa_version() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true; }
codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")

backports=
if [ "$codename" = bookworm ] && [ "${DGOR_SYSTEM_MESA:-0}" != 1 ]; then
  installed=$(mesa_version)
  # Only where lavapipe is (or is about to be) the driver: a GPU machine without it is not ours.
  if [ -z "$installed" ] && have_loader && have_icd; then
    exit 0
  fi
  case "$installed" in
    2[4-9].*|[3-9][0-9].*) exit 0 ;;  # already Mesa 24 or newer
  esac
  backports=bookworm-backports
elif have_loader && have_icd; then
  exit 0
fi

apt_install() {
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null
}
if [ -n "$backports" ]; then
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # The machine's own bookworm mirror, with the suite changed: deb822 (.sources) or one-line.
    stanza=$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '
      /^URIs:/ { uris = $0 } /^Signed-By:/ { key = $0 } /^Components:/ { comp = $0 }
      /^Suites:/ && / bookworm( |$)/ { hit = 1 }
      /^$/ { if (hit && !done) { print "Types: deb"; print uris; print "Suites: bookworm-backports";
                                 print comp; if (key) print key; done = 1 }
             hit = 0; uris = key = comp = "" }
      END { if (hit && !done) { print "Types: deb"; print uris; print "Suites: bookworm-backports";
                                print comp; if (key) print key } }')
    if [ -n "$stanza" ]; then
      echo "$stanza" | $SUDO tee /etc/apt/sources.list.d/dgor-backports.sources >/dev/null
    else
      line=$(grep -hE '^deb [^ ]+ bookworm ' /etc/apt/sources.list 2>/dev/null | head -n 1 || true)
      [ -n "$line" ] && echo "$line" | sed 's/ bookworm / bookworm-backports /' |
        $SUDO tee /etc/apt/sources.list.d/dgor-backports.list >/dev/null
    fi
  fi
  echo "installing lavapipe from bookworm-backports (Mesa 25) and the Vulkan loader…" >&2
  $SUDO apt-get update -qq
  if apt_install -t bookworm-backports mesa-vulkan-drivers libvulkan1; then
    echo "lavapipe: mesa-vulkan-drivers $(mesa_version)" >&2
    exit 0
  fi
  echo "warning: bookworm-backports is not reachable; installing bookworm's Mesa 22.3" >&2
fi
echo "installing the Vulkan loader and lavapipe (mesa-vulkan-drivers)…" >&2
$SUDO apt-get update -qq
apt_install mesa-vulkan-drivers libvulkan1
echo "lavapipe: mesa-vulkan-drivers $(mesa_version)" >&2
