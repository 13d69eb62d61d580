#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs a command while freezing it (SIGSTOP, every thread at once) for STALL_S seconds (default
# 0.8) at random intervals of 0.1-0.5 s: scheduling delays far longer than a heartbeat period or
# a link timeout, as a machine whose cores are busy with other work (or ThreadSanitizer) gives.
# A test that passes only when its threads run on time fails here; the house rule says none may.
#
#   scripts/stall.sh build/tests/test_io_network --gtest_filter='Network.*Link*'
#
# The exit status is the command's. The freezer ends with the command.
set -uo pipefail
stall=${STALL_S:-0.8}
"$@" &
pid=$!
(
  sleep 0.3
  while kill -0 "$pid" 2> /dev/null; do
    kill -STOP "$pid" 2> /dev/null
    sleep "$stall"
    kill -CONT "$pid" 2> /dev/null
    sleep "0.$((RANDOM % 5 + 1))"
  done
) &
freezer=$!
wait "$pid"
rc=$?
kill "$freezer" 2> /dev/null
kill -CONT "$pid" 2> /dev/null
wait "$freezer" 2> /dev/null
exit "$rc"
