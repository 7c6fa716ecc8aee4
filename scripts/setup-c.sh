#!/usr/bin/env bash
# Installs CMake for the C binding's test (bindings/c, examples/c) when it is missing; a C and a
# C++ compiler are expected already (Rust's linker needs `cc`). Safe to run repeatedly.
set -euo pipefail
if command -v cmake >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
echo "installing cmake…" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq cmake >/dev/null
