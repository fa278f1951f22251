#!/bin/sh
# Debian packages cpo uses outside Python, installed when missing and possible (root + apt-get):
#   libusb-1.0-0               open3d needs it at import time (else cpo ray-casts with Embree via trimesh)
#   chromium, chromium-driver  the designer's browser test (skipped without them)
#   libpcl-dev, pkg-config     the Point Cloud Library (without recommends), for the VCCS baseline
#                              of the supervoxel benchmark: cpo-vccs, built by .ci/build-vccs.sh
#                              (the VCCS test skips without it)
missing=""
lean=""
command -v pkg-config >/dev/null 2>&1 || lean="$lean pkg-config"
ls /usr/include/pcl-*/pcl/segmentation/supervoxel_clustering.h >/dev/null 2>&1 || lean="$lean libpcl-dev"
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || missing="$missing libusb-1.0-0"
command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
command -v chromedriver >/dev/null 2>&1 || missing="$missing chromium-driver"
[ -z "$missing$lean" ] && exit 0
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing Debian packages:$missing$lean"
  apt-get update -qq >/dev/null 2>&1
  # shellcheck disable=SC2086
  [ -z "$missing" ] || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null 2>&1 \
    || echo "warning: could not install$missing (see the comments in .ci/system-deps.sh)"
  # shellcheck disable=SC2086
  [ -z "$lean" ] || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $lean >/dev/null 2>&1 \
    || echo "warning: could not install$lean (see the comments in .ci/system-deps.sh)"
else
  echo "warning: missing Debian packages:$missing$lean (not root or no apt-get); see .ci/system-deps.sh for what each is for"
fi
exit 0
