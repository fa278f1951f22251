#!/bin/sh
# Debian packages cpo uses outside Python, installed when missing and possible (root + apt-get):
#   libusb-1.0-0               open3d needs it at import time (else cpo ray-casts with Embree via trimesh)
#   chromium, chromium-driver  the designer's browser test (skipped without them)
missing=""
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || missing="$missing libusb-1.0-0"
command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
command -v chromedriver >/dev/null 2>&1 || missing="$missing chromium-driver"
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing Debian packages:$missing"
  # shellcheck disable=SC2086
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing) \
    >/dev/null 2>&1 || echo "warning: could not install$missing (see the comments in .ci/system-deps.sh)"
else
  echo "warning: missing Debian packages:$missing (not root or no apt-get); see .ci/system-deps.sh for what each is for"
fi
exit 0
