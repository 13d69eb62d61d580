#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Furrow: one script, two jobs (see README.md).
#   ./setup.sh run    install Debian packages, build, make the default dataset, run the main job
#   ./setup.sh test [STAGE...]  install Debian packages, build, run the default test stages (or the
#                     named ones): ctest, install (an out-of-tree plugin against the installed
#                     package), package (the .deb), asan_plugins (framework and plugin tests
#                     under ASan/UBSan), tsan (executor, live-mode and reader-thread tests under
#                     ThreadSanitizer, on a TSan-built oneTBB), fuzz (every parser's libFuzzer
#                     target for FUZZ_SECONDS each); only when named: asan (every test under
#                     ASan/UBSan); docs/testing.md
#   ./setup.sh package  install Debian packages, build, make build/furrow_<version>_<arch>.deb
# Environment: JOBS (default 2), BUILD_DIR (default build), FURROW_SKIP_APT=1 to skip apt-get,
#   FUZZ_SECONDS (default 15: time per fuzz target in `test`),
#   FURROW_WITH_FFTW=1 to build phase correlation on FFTW 3 (GPL-2+: the binaries become GPL; the
#   default build and the .deb use OpenCV's DFT and stay Apache-2.0); FURROW_FFT=kissfft for
#   KissFFT (BSD-3, slower than OpenCV's DFT here: docs/vo.md).
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$PWD
JOBS=${JOBS:-2}
BUILD_DIR=${BUILD_DIR:-build}
# ccache: paths below the checkout are hashed relative to it, so a fresh clone elsewhere (CI)
# reuses what an earlier build compiled.
export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=1

PACKAGES=(build-essential cmake ccache pkg-config git dpkg-dev file
  libopencv-dev libeigen3-dev libtbb-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libzmq3-dev cppzmq-dev libdeflate-dev
  python3 python3-matplotlib python3-numpy python3-dev pybind11-dev libboost-dev
  clang libclang-rt-14-dev
  graphviz  # the `furrow dot G.yaml | dot -Tsvg` of README and docs (a tool, not linked)
  chromium)  # chromium: only the live view's browser test (not in the .deb)
# Explicit, so an old build folder configured with another back end is switched back.
FFT_ARGS=(-DFURROW_WITH_FFTW=OFF "-DFURROW_FFT=${FURROW_FFT:-opencv}")
if [ "${FURROW_WITH_FFTW:-0}" = 1 ]; then
  PACKAGES+=(libfftw3-dev)
  FFT_ARGS=(-DFURROW_WITH_FFTW=ON)
elif [ "${FURROW_FFT:-opencv}" = kissfft ]; then
  PACKAGES+=(libkissfft-dev)
fi

log() { printf '\n== %s\n' "$*" >&2; }

# Runs a stage and logs how long it took (the end of `./setup.sh test` lists them all).
STAGE_TIMES=()
timed() {
  local name=$1 t0=$SECONDS
  shift
  "$@"
  local took=$((SECONDS - t0))
  STAGE_TIMES+=("$name=${took}s")
  log "stage $name passed in $took s"
}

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
  configure_build "$BUILD_DIR" "${FFT_ARGS[@]}"
  cmake --build "$BUILD_DIR" -j"$JOBS"
}

# The main job: the thesis's field test on a small simulated dataset made by the repository.
test_ctest() {
  log "unit, plugin and integration tests (ctest, $BUILD_DIR)"
  (cd "$BUILD_DIR" && ctest --output-on-failure -j"$JOBS" --timeout 600)
}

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

# The sanitizer trees build at -O1 (-O2/-O3 take longer to compile and hide less, -O0 runs the
# image-heavy tests several times slower) and only what their tests need. The ASan tree, which
# builds everything, keeps line tables only (-g1: all its reports need, and cheaper to compile).
SAN_BUILD=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DFURROW_BUILD_BENCHMARKS=OFF)

# The framework tests and the plugin tests that matter most for memory errors, under ASan +
# UBSan, in one tree: the framework's own tests (loader, graph, executor, CLI, faults, output
# files), the VO algorithms and nodes, the EKF and its nodes, the io readers (dataset, PNG) and
# the wire decoder, the actuation sink / frame protocol / receiver, stereo, undistortion. Only
# their targets are built (cmake --build --target; furrow_framework_tests brings the `furrow` CLI
# and the fixture plugins the framework tests run), not all of `asan`. One tree instead of a
# util-only framework tree beside a plugin tree: libfurrow and the CLI, most of a framework
# tree's build, are compiled once (docs/testing.md, "Stage times"). Tests that mean nothing under
# ASan skip themselves and say why (FURROW_SKIP_UNDER_ASAN, tests/support/sanitizer.hpp); the
# targets not built here (end-to-end graph runs, sim rendering) are the `_NOT_BUILT` entries.
ASAN_PLUGIN_TESTS=(furrow_framework_tests test_vo_core test_vo_nodes test_fusion_core
  test_fusion_nodes test_io_dataset test_io_png_reader test_io_wire test_actuation test_stereo
  test_undistort)
test_asan_plugins() {
  log "framework, vo, fusion, io, actuation, stereo and undistort tests under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan-plugins)"
  configure_build build-asan-plugins "${SAN_BUILD[@]}" "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
    -DFURROW_SANITIZE=address "-DFURROW_PLUGINS=util;io;vo;undistort;stereo;fusion;actuation"
  cmake --build build-asan-plugins -j"$JOBS" --target "${ASAN_PLUGIN_TESTS[@]}"
  (cd build-asan-plugins && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest -L '^(framework|vo|fusion|io|actuation|stereo|undistort)$' -E '_NOT_BUILT$' \
      --output-on-failure -j"$JOBS" --timeout 900)
}

# Every framework, plugin, eval, ab and calibrate test under ASan + UBSan, except label `slow`
# (test_control_closed_loop: the whole closed-loop system, 30-40 s of CPU in Release, several
# minutes under ASan; its parts run here in test_control and test_control_model_loop). The
# end-to-end runs whose time goes into rendering simulated views skip themselves under ASan and
# say why (FURROW_SKIP_UNDER_ASAN in the test; their renderer, nodes and graphs are exercised by
# smaller tests), and SplitGraphs.* runs in test_tsan.
test_asan() {
  log "framework, plugin and tool tests under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan, all but label slow)"
  configure_build build-asan "${SAN_BUILD[@]}" "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
    -DFURROW_SANITIZE=address -DFURROW_PLUGINS=all
  cmake --build build-asan -j"$JOBS"
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest -LE '^slow$' --output-on-failure -j"$JOBS" --timeout 900)
}

# oneTBB built with ThreadSanitizer, so that TSan sees the scheduler's own synchronisation (task
# spawning, work stealing, the task pool's reuse of memory, wait_for_all). Debian ships no such
# build; this one is made once from Debian's own source package of the installed libtbb-dev version
# (same patches, same headers, same soname libtbb.so.12) and cached under
# ${XDG_CACHE_HOME:-~/.cache}/furrow/tbb-tsan-<version>. Furrow still compiles against
# /usr/include (byte-identical headers: the same source package) so ccache's objects stay valid;
# the TSan tests load this libtbb.so.12 through LD_LIBRARY_PATH, checked with ldd in test_tsan.
# tbbmalloc is not built: libtbb then falls back to malloc/free, which TSan intercepts.
# Prints the prefix on stdout; everything else goes to stderr.
tbb_tsan_prefix() {
  local version prefix work
  version=$(dpkg-query -W -f='${Version}' libtbb-dev)
  prefix="${XDG_CACHE_HOME:-$HOME/.cache}/furrow/tbb-tsan-$version"
  if [ -f "$prefix/lib/libtbb.so.12" ]; then echo "$prefix"; return 0; fi
  log "building oneTBB $version with ThreadSanitizer into $prefix (once; Debian source package)"
  work=$(mktemp -d)
  # The source comes through apt from the mirrors already configured: their `deb` entries, turned
  # into `deb-src` in a private apt state under $work (the machine's apt configuration and lists
  # are not touched, and no root is needed for this part).
  mkdir -p "$work/apt/parts" "$work/apt/lists/partial" "$work/apt/cache/archives/partial"
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] && sed 's/^Types:.*\bdeb\b.*/Types: deb-src/' "$f" > "$work/apt/parts/$(basename "$f")"
  done
  { grep -hE '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null || true; } |
    sed 's/^deb /deb-src /' > "$work/apt/sources.list"
  local apt_opts=(-o "Dir::Etc::SourceList=$work/apt/sources.list" -o "Dir::Etc::SourceParts=$work/apt/parts"
    -o "Dir::State::Lists=$work/apt/lists" -o "Dir::Cache=$work/apt/cache" -o "Debug::NoLocking=1")
  (cd "$work" && apt-get "${apt_opts[@]}" update -qq >&2 &&
    apt-get "${apt_opts[@]}" source --download-only -qq "onetbb=$version" >&2) ||
    { echo "could not fetch Debian's onetbb $version source (is a Debian mirror reachable?)" >&2; rm -rf "$work"; return 1; }
  # apt checked the files against the signed Sources index; dpkg-source's own check of the .dsc
  # signature needs debian-keyring (not installed), so its warning is left in a log.
  (cd "$work" && dpkg-source -x ./onetbb_*.dsc src > "$work/unpack.log" 2>&1) ||
    { cat "$work/unpack.log" >&2; rm -rf "$work"; return 1; }
  cmake -S "$work/src" -B "$work/build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=gcc \
    -DCMAKE_CXX_COMPILER=g++ -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_STRICT=OFF \
    -DTBBMALLOC_BUILD=OFF -DTBB_ENABLE_IPO=OFF -DCMAKE_INSTALL_PREFIX="$prefix.tmp" \
    -DCMAKE_INSTALL_LIBDIR=lib > "$work/configure.log" 2>&1 &&
    cmake --build "$work/build" -j"$JOBS" > "$work/build.log" 2>&1 &&
    cmake --install "$work/build" > /dev/null 2>&1 ||
    { tail -40 "$work/configure.log" "$work/build.log" >&2; rm -rf "$work" "$prefix.tmp"; return 1; }
  # Only a complete install becomes the cache (an interrupted build leaves no half prefix).
  rm -rf "$prefix" && mv "$prefix.tmp" "$prefix"
  rm -rf "$work"
  echo "$prefix"
}

# The executor's lock-free parts and the live mode under ThreadSanitizer: the framework executor
# tests (replay and live, 1/2/8 threads), io.publish/io.subscribe and a live EKF graph
# (test_io_network), the actuation sink's sender thread and live graphs (test_actuation), and a
# one-thread replay with the dataset reader's decoder threads (test_io_dataset), all
# on the TSan-built oneTBB above (tbb_tsan_prefix), so the scheduler's hand-offs are seen and
# nothing of oneTBB is suppressed (tests/tsan.supp says what is, for libzmq, and why).
# TSAN_SPLIT=1 adds SplitGraphs.* (station and tractor as separate `furrow` processes): it needs
# every plugin built with TSan (vo, stereo, sim's renderer...) and renders the simulated views
# under TSan, too long for CI (docs/testing.md).
# IoDatasetThreads.* (test_io_dataset) is a one-thread replay while the dataset's reader threads
# decode ahead (prefetch): it checks the executor's one-thread claim (Runtime::solo_), which
# holds only if no chain ever runs on another thread. Network.LoopbackLatency (a measurement)
# skips itself under any sanitizer.
TSAN_TESTS=(test_framework_executor test_io_network test_actuation test_io_dataset)
TSAN_SUITES='Executor[A-Za-z]*|Network|ActuationSink[A-Za-z]*|IoDatasetThreads'
if [ "${TSAN_SPLIT:-0}" = 1 ]; then
  TSAN_TESTS+=(test_io_split_graphs)
  TSAN_SUITES+='|SplitGraphs'
fi
TSAN_FILTER="^((Threads|Modes)/)?($TSAN_SUITES)\\."
test_tsan() {
  log "executor, live-mode and actuation tests under ThreadSanitizer (build-tsan, TSan-built oneTBB)"
  local tbb
  tbb=$(tbb_tsan_prefix)
  configure_build build-tsan "${SAN_BUILD[@]}" "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g -DNDEBUG" \
    -DFURROW_SANITIZE=thread \
    "-DFURROW_PLUGINS=util;io;vo;undistort;stereo;fusion;sim;actuation"
  cmake --build build-tsan -j"$JOBS" --target "${TSAN_TESTS[@]}"
  # Every test binary (and the `furrow` the split-graph tests start) must load the instrumented
  # libtbb, not Debian's: that one would bring back hundreds of reports TSan cannot judge.
  local t
  for t in "${TSAN_TESTS[@]/#/tests/}" bin/furrow; do
    [ -f "build-tsan/$t" ] || [ "$t" = bin/furrow ] || { echo "build-tsan/$t was not built" >&2; return 1; }
    [ -f "build-tsan/$t" ] || continue
    # (no grep -q: with pipefail, ldd killed by SIGPIPE would fail the check)
    LD_LIBRARY_PATH="$tbb/lib" ldd "build-tsan/$t" | grep -F "libtbb.so.12 => $tbb/lib/" > /dev/null ||
      { echo "build-tsan/$t does not load $tbb/lib/libtbb.so.12" >&2; return 1; }
  done
  # halt_on_error: the first report fails the test (and a `furrow` child exits non-zero), so no
  # race goes by as a warning in a passing log.
  # OPENCV_FOR_THREADS_NUM=1: OpenCV runs its parallel_for_ bodies on the calling thread. Its
  # TBB backend instantiates oneTBB's header templates (parallel_for's tree, wait_context's
  # atomic release) inside Debian's uninstrumented libopencv_core, so TSan sees the waiting
  # thread's acquire in libtbb but never the worker's release, and reports the next
  # task_group_context on the same stack as a race with the previous one (seen in SplitGraphs:
  # cv::imdecode in the dataset reader against cv::remap in undistort, both only in libtbb and
  # libopencv_core). TSan cannot judge OpenCV's threads; every Furrow thread still runs.
  (cd build-tsan && LD_LIBRARY_PATH="$tbb/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" \
    OPENCV_FOR_THREADS_NUM=1 TSAN_OPTIONS="suppressions=$ROOT/tests/tsan.supp halt_on_error=1 second_deadlock_stack=1 history_size=4" \
    ctest -R "$TSAN_FILTER" --output-on-failure -j"$JOBS" --timeout 900)
}

# Each parser of outside input, FUZZ_SECONDS (default 15) per target on a copy of its committed
# seeds (libFuzzer adds what it finds to the first corpus folder): fuzzer name, seeds, dictionary.
FUZZERS=(
  "fuzz_graph_loader tests/framework/fuzz_corpus tests/framework/fuzz_graph.dict"
  "fuzz_frame_decoder tests/plugins/actuation/fuzz_corpus -"
  "fuzz_png_reader tests/plugins/io/fuzz_corpus/png_reader -"
  "fuzz_wire tests/plugins/io/fuzz_corpus/wire tests/plugins/io/fuzz_wire.dict"
  "fuzz_dataset tests/plugins/io/fuzz_corpus/dataset -"
  "fuzz_tum tests/eval/fuzz_corpus -"
  "fuzz_scenario tests/plugins/sim/fuzz_corpus tests/plugins/sim/fuzz_scenario.dict"
  "fuzz_experiment tests/ab/fuzz_corpus tests/ab/fuzz_experiment.dict"
)
test_fuzz() {
  local seconds=${FUZZ_SECONDS:-15}
  log "fuzzing every parser of outside input, $seconds s each (build-fuzz, clang + libFuzzer + ASan/UBSan)"
  CXX=clang++ CC=clang configure_build build-fuzz -DFURROW_FUZZ=ON -DFURROW_BUILD_TESTS=ON \
    -DFURROW_BUILD_BENCHMARKS=OFF "-DFURROW_PLUGINS=util;io;sim"
  cmake --build build-fuzz -j"$JOBS" --target furrow_fuzzers
  local entry name seeds dict corpus
  for entry in "${FUZZERS[@]}"; do
    read -r name seeds dict <<< "$entry"
    corpus=$(mktemp -d)
    cp "$seeds"/* "$corpus"/
    local args=(-max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048)
    [ "$dict" != - ] && args+=(-dict="$dict")
    echo "-- $name: $seconds s on $(ls "$seeds" | wc -l) seeds"
    # A crash leaves crash-<sha1> in build-fuzz/ (docs/testing.md: reproduce, then add it to the
    # seeds with a unit test).
    ./build-fuzz/tests/"$name" "${args[@]}" -artifact_prefix=build-fuzz/ "$corpus" 2> "build-fuzz/$name.log" ||
      { tail -60 "build-fuzz/$name.log"; rm -rf "$corpus"; return 1; }
    grep -E "^stat::number_of_executed_units" "build-fuzz/$name.log" || true
    rm -rf "$corpus"
  done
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
  # The Python module, where Debian's python3 finds it (/usr/lib/python3/dist-packages), with its
  # plugins found from its own folder (docs/python.md).
  ls "$root"/usr/lib/python3/dist-packages/furrow/_furrow*.so > /dev/null ||
    { echo "package lacks the furrow Python module"; return 1; }
  (cd "$root" && env -u FURROW_PLUGIN_PATH PYTHONPATH="$root/usr/lib/python3/dist-packages" /usr/bin/python3 -c \
    "import furrow; t = {n['type'] for n in furrow.node_types()}; assert 'python.node' in t and 'vo.klt' in t, t") ||
    { echo "the packaged furrow module does not import or finds no plugins"; return 1; }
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
    shift
    stages=("$@")
    # asan (every test) is not in the default list: its cold build is too long for CI
    # (docs/testing.md, "Stage times"); asan_plugins covers the framework and the plugins that
    # matter most for memory errors.
    [ ${#stages[@]} -eq 0 ] && stages=(ctest install package asan_plugins tsan fuzz)
    for stage in "${stages[@]}"; do
      case "$stage" in
        ctest | install | package | asan_plugins | asan | tsan | fuzz) ;;
        asan_framework) echo "stage asan_framework is now part of asan_plugins (one ASan tree)" >&2; exit 2 ;;
        *) echo "unknown test stage '$stage' (ctest install package asan_plugins asan tsan fuzz)" >&2; exit 2 ;;
      esac
    done
    install_packages
    case " ${stages[*]} " in
      *" ctest "* | *" install "* | *" package "*) timed build build_main ;;
    esac
    for stage in "${stages[@]}"; do
      case "$stage" in
        ctest) timed ctest test_ctest ;;
        install) timed install test_install ;;
        package) timed package test_package ;;
        asan_plugins) timed asan_plugins test_asan_plugins ;;
        asan) timed asan test_asan ;;
        tsan) timed tsan test_tsan ;;
        fuzz) timed fuzz test_fuzz ;;
      esac
    done
    log "all tests passed; stage times: ${STAGE_TIMES[*]}"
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
