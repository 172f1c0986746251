#!/usr/bin/env bash
# expect_exit.sh CODE PATTERN CMD...: runs CMD, passes when it exits with CODE and its output matches PATTERN.
code=$1; pattern=$2; shift 2
out=$("$@" 2>&1); rc=$?
if [ "$rc" != "$code" ]; then echo "expected exit $code, got $rc: $out"; exit 1; fi
if ! grep -qE -- "$pattern" <<<"$out"; then echo "output does not match '$pattern': $out"; exit 1; fi
echo "ok: exit $rc"
