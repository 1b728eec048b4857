#!/usr/bin/env bash
# Installs what the report's browser test needs: Debian's chromium and the
# DejaVu fonts (so pages render text in a minimal image). Does nothing when
# both are present. Needs root (or sudo) and apt-get.
set -euo pipefail

need=()
command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ] || need+=(chromium)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)

if [ ${#need[@]} -eq 0 ]; then
  echo "install-chromium: chromium and fonts-dejavu-core already installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update
$sudo apt-get install -y "${need[@]}"
/usr/bin/chromium --version 2>/dev/null || true
