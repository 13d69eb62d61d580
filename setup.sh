#!/usr/bin/env bash
# Furrow: one script, two jobs (see README.md).
#   ./setup.sh run    install Debian packages, build, make the default dataset, run the main job
#   ./setup.sh test   install Debian packages, build, run every test (incl. ASan/UBSan, fuzzing,
#                     an out-of-tree plugin against the installed package, the .deb)
#   ./setup.sh package  install Debian packages, build, make build/furrow_<version>_<arch>.deb
# Environment: JOBS (default 2), BUILD_DIR (default build), FURROW_SKIP_APT=1 to skip apt-get,
#   FURROW_WITH_FFTW=1 to build phase correlation on FFTW 3 (GPL-2+: the binaries become GPL; the
#   default build and the .deb use OpenCV's DFT and stay Apache-2.0).
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$PWD
JOBS=${JOBS:-2}
BUILD_DIR=${BUILD_DIR:-build}
# ccache: paths below the checkout are hashed relative to it, so a fresh clone elsewhere (CI)
# reuses what an earlier build compiled.
export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=1

PACKAGES=(build-essential cmake ccache pkg-config git dpkg-dev file
  libopencv-dev libeigen3-dev libtbb-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libzmq3-dev cppzmq-dev libdeflate-dev
  python3 python3-matplotlib python3-numpy
  clang libclang-rt-14-dev)
FFTW_ARGS=(-DFURROW_WITH_FFTW=OFF)  # explicit, so an old build folder configured ON is switched back
if [ "${FURROW_WITH_FFTW:-0}" = 1 ]; then
  PACKAGES+=(libfftw3-dev)
  FFTW_ARGS=(-DFURROW_WITH_FFTW=ON)
fi

log() { printf '\n== %s\n' "$*" >&2; }

install_packages() {
  [ "${FURROW_SKIP_APT:-0}" = 1 ] && return 0
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

configure_build() {  # dir, extra cmake args...
  local dir=$1; shift
  cmake -S "$ROOT" -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" > "$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log"; return 1; }
}

build_main() {
  log "building ($BUILD_DIR, -j$JOBS)"
  configure_build "$BUILD_DIR" "${FFTW_ARGS[@]}"
  cmake --build "$BUILD_DIR" -j"$JOBS"
}

# The main job: the thesis's field test on a small simulated dataset made by the repository.
main_job() {
  local furrow="$BUILD_DIR/bin/furrow"
  local dataset=${DATASET:-data/default}
  local out=${OUT:-out/default}
  if [ -f graphs/field_test.yaml ] && [ -f scenarios/small_default.yaml ] && "$furrow" sim --help > /dev/null 2>&1; then
    if [ ! -f "$dataset/dataset.yaml" ]; then
      log "generating the default dataset into $dataset (scenarios/small_default.yaml)"
      "$furrow" sim scenarios/small_default.yaml --out "$dataset"
    fi
    log "running graphs/field_test.yaml on $dataset"
    "$furrow" run graphs/field_test.yaml --var dataset="$dataset" --var out="$out" --stats
    log "evaluating $out/trajectory.tum against $dataset/groundtruth.tum"
    "$furrow" eval --est "$out/trajectory.tum" --gt "$dataset/groundtruth.tum" --plots "$out/plots" \
      --json "$out/eval.json"
  else
    log "running graphs/hello.yaml (framework smoke graph)"
    "$furrow" run graphs/hello.yaml --var out="$out" --stats
  fi
  log "done: results in $out"
}

test_sanitized() {
  log "framework tests under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan)"
  # Only the util plugin: the framework tests need nothing else, and this keeps the stage short.
  configure_build build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFURROW_SANITIZE=ON \
    -DFURROW_BUILD_BENCHMARKS=OFF -DFURROW_PLUGINS=util
  cmake --build build-asan -j"$JOBS" --target furrow_framework_tests
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest -L framework --output-on-failure -j"$JOBS")
}

test_fuzz() {
  log "fuzzing the graph loader and the actuator frame decoder, 30 s each (build-fuzz, clang + libFuzzer)"
  CXX=clang++ CC=clang configure_build build-fuzz -DFURROW_FUZZ=ON -DFURROW_BUILD_TESTS=ON \
    -DFURROW_BUILD_BENCHMARKS=OFF -DFURROW_PLUGINS=util
  cmake --build build-fuzz -j"$JOBS" --target fuzz_graph_loader fuzz_frame_decoder
  local corpus
  # On copies of the seeds: libFuzzer adds what it finds to the first corpus folder.
  corpus=$(mktemp -d)
  cp tests/framework/fuzz_corpus/* "$corpus"/
  ./build-fuzz/tests/fuzz_graph_loader -max_total_time=30 -print_final_stats=1 "$corpus"
  rm -rf "$corpus"
  corpus=$(mktemp -d)
  cp tests/plugins/actuation/fuzz_corpus/* "$corpus"/
  ./build-fuzz/tests/fuzz_frame_decoder -max_total_time=30 -print_final_stats=1 "$corpus"
  rm -rf "$corpus"
}

test_install() {
  log "install into a temporary prefix, build the out-of-tree example plugin against it, run it"
  local prefix work
  prefix=$(mktemp -d)
  work=$(mktemp -d)
  cmake --install "$BUILD_DIR" --prefix "$prefix" > /dev/null
  cmake -S examples/out_of_tree_plugin -B "$work/build" -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log" 2>&1 ||
    { cat "$work/configure.log"; return 1; }
  cmake --build "$work/build" -j"$JOBS"
  env -u FURROW_PLUGIN_PATH FURROW_PLUGIN_PATH="$work/build" "$prefix/bin/furrow" run \
    examples/out_of_tree_plugin/graph.yaml --var out="$work/out"
  local lines
  lines=$(wc -l < "$work/out/above.csv")
  [ "$lines" -eq 41 ] || { echo "out-of-tree example wrote $lines lines, expected 41"; return 1; }
  # The installed binary finds its own plugins without any environment variable, and runs the
  # installed graphs, also once frozen (docs/deploy.md).
  env -u FURROW_PLUGIN_PATH "$prefix/bin/furrow" nodes util.counter > /dev/null
  env -u FURROW_PLUGIN_PATH "$prefix/bin/furrow" freeze "$prefix/share/furrow/graphs/hello.yaml" \
    --var out="$work/installed" -o "$work/frozen.yaml"
  (cd "$work" && env -u FURROW_PLUGIN_PATH "$prefix/bin/furrow" run frozen.yaml)
  lines=$(wc -l < "$work/installed/values.csv")
  [ "$lines" -eq 301 ] || { echo "installed hello.yaml wrote $lines lines, expected 301"; return 1; }
  [ -f "$prefix/lib/systemd/system/furrow@.service" ] || { echo "systemd unit not installed"; return 1; }
  rm -rf "$prefix" "$work"
  echo "install: ok"
}

# The Debian package: built with cpack, unpacked (not installed: that needs root and changes the
# machine) and its binary run from the unpacked tree.
build_package() {
  log "building the Debian package (cpack)"
  (cd "$BUILD_DIR" && cpack -G DEB > cpack.log 2>&1) || { cat "$BUILD_DIR/cpack.log"; return 1; }
  local deb
  deb=$(ls -t "$BUILD_DIR"/furrow_*.deb | head -1)
  echo "package: $deb"
  dpkg-deb --info "$deb" | grep -E "Package|Version|Depends"
}

test_package() {
  build_package
  local deb root
  deb=$(ls -t "$BUILD_DIR"/furrow_*.deb | head -1)
  root=$(mktemp -d)
  dpkg-deb -x "$deb" "$root"
  for f in usr/bin/furrow usr/lib/systemd/system/furrow@.service usr/share/furrow/graphs/field_test.yaml \
      usr/share/doc/furrow/deploy.md usr/share/doc/furrow/copyright usr/share/doc/furrow/licences.md; do
    [ -e "$root/$f" ] || { echo "package lacks /$f"; return 1; }
  done
  env -u FURROW_PLUGIN_PATH "$root/usr/bin/furrow" check "$root/usr/share/furrow/graphs/field_test.yaml" > /dev/null
  rm -rf "$root"
  echo "package: ok"
}

case "${1:-}" in
  run)
    install_packages
    build_main
    main_job
    ;;
  test)
    install_packages
    build_main
    log "unit, plugin and integration tests (ctest)"
    (cd "$BUILD_DIR" && ctest --output-on-failure -j"$JOBS" --timeout 600)
    test_install
    test_package
    test_sanitized
    test_fuzz
    log "all tests passed"
    ;;
  package)
    install_packages
    build_main
    build_package
    ;;
  *)
    echo "usage: ./setup.sh run|test|package" >&2
    exit 2
    ;;
esac
