#!/bin/sh
# Build cpo-vccs (VCCS supervoxels from the Point Cloud Library, analysis/native/vccs.cpp)
# into the given bin folder when Debian's libpcl-dev is installed; say so when it is not.
#   sh .ci/build-vccs.sh .venv/bin
bin="${1:-.venv/bin}"
src="$(dirname "$0")/../analysis/native/vccs.cpp"
if ! pkg-config --exists pcl_segmentation 2>/dev/null; then
  echo "note: libpcl-dev is not installed: cpo-vccs (the VCCS baseline of make bench-supervoxels) is not built"
  exit 0
fi
if [ -x "$bin/cpo-vccs" ] && [ "$bin/cpo-vccs" -nt "$src" ]; then
  exit 0
fi
echo "building $bin/cpo-vccs (PCL $(pkg-config --modversion pcl_segmentation))"
# shellcheck disable=SC2046
g++ -O2 -std=c++17 -w $(pkg-config --cflags pcl_segmentation) "$src" -o "$bin/cpo-vccs.tmp" \
  $(pkg-config --libs pcl_segmentation) && mv "$bin/cpo-vccs.tmp" "$bin/cpo-vccs" \
  || { rm -f "$bin/cpo-vccs.tmp"; echo "warning: could not build cpo-vccs"; }
exit 0
