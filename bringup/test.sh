#!/usr/bin/env bash
# Installs what is missing, builds, and runs the test suite.
#   bringup/test.sh            all tests (Release build)
#   bringup/test.sh --quick    skip tests labelled slow
#   bringup/test.sh --tsan     also build the threaded tests with ThreadSanitizer and run them
#   bringup/test.sh --asan     run the whole suite under ASan + UBSan instead of the Release build
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0; tsan=0; asan=0
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    --tsan) tsan=1 ;;
    --asan) asan=1 ;;
    *) echo "test.sh: unknown option '$arg'" >&2; exit 2 ;;
  esac
done

bringup/install-deps.sh
preset=release
[ $asan -eq 0 ] || preset=asan
bringup/build.sh $preset
ctest_args=(--test-dir "build/$preset" --output-on-failure -j"$(nproc)" --timeout 900)
[ $quick -eq 0 ] || ctest_args+=(-LE slow)
ctest "${ctest_args[@]}"

if [ $tsan -eq 1 ]; then
  # Only the threaded parts (queues, snapshots, the tracking/mapping pipeline) to fit CI's time budget.
  bringup/build.sh tsan --target modslam_concurrency_tests
  # OpenCV's own thread pool lives in uninstrumented libraries, so TSan cannot see its synchronisation:
  # run OpenCV single-threaded here. bringup/tsan.supp lists the third-party code TSan cannot model.
  OPENCV_FOR_THREADS_NUM=1 TSAN_OPTIONS="halt_on_error=1 suppressions=$PWD/bringup/tsan.supp" \
    ctest --test-dir build/tsan --output-on-failure -L threads --timeout 900
fi
