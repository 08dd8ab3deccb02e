#!/usr/bin/env bash
# The project's test command: set up (idempotent), then run the Python test
# suite once against each LAMMPS build, and its GPU tests (tests/test_gpu*.py)
# on the gpu flavour (LAMMPS with the GPU package on PoCL, built once by
# `scripts/setup.sh gpu`: 8 min on a fresh 2-core machine, up to 19 min on a busy one;
# LJBREAK_TEST_GPU=0 leaves it out; LJBREAK_TEST_GPU_MIXED=1 builds the mixed
# precision too, whose test is skipped otherwise).
# Extra arguments go to pytest. Fails if the linter (ruff) finds a problem, or if
# any run fails, collects no tests, or passes none.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

flavors=(debian current)
if [[ ${LJBREAK_TEST_GPU:-1} != 0 ]]; then
    flavors+=(gpu)
    bash scripts/setup.sh gpu
    [[ ${LJBREAK_TEST_GPU_MIXED:-0} == 0 ]] || bash scripts/setup.sh gpu mixed
else
    bash scripts/setup.sh
fi

results=build/test-results
mkdir -p "$results"
failed=0 total_passed=0 total_failed=0 total_skipped=0
summary=()

# The linter first: an undefined or redefined name, or a function above complexity 15,
# fails CI here, not in a benchmark run. Every Python file of the checkout (ruff leaves out
# build/ and .venv/), so that a new folder of scripts is linted too.
echo "[test] lint: ruff check . (rules: pyproject.toml)"
if .venv/current/bin/ruff check .; then
    summary+=("lint ok")
else
    echo "[test] lint: ruff found problems (above)" >&2
    summary+=("lint FAILED")
    failed=1
fi
# The suites of the flavours side by side (LJBREAK_TEST_SERIAL=1: one after the other): most
# tests run LAMMPS on one rank, so one suite alone leaves a core of a 2-core machine idle.
# Each has its own log, JUnit report and pytest temporary folder, and writes no pytest cache,
# so they share no state (every test works in its own tmp_path); the logs are printed whole
# once all have ended.
run_suite() {
    local flavor=$1 tests=(tests) start=$SECONDS rc=0
    shift
    [[ $flavor != gpu ]] || tests=(tests/test_gpu*.py)
    echo "[test] $flavor: python -m pytest ${tests[*]} -ra --durations=25 $*"
    scripts/with-lammps "$flavor" python -m pytest "${tests[@]}" -ra --durations=25 -p no:cacheprovider \
        --basetemp="${TMPDIR:-/tmp}/ljbreak-pytest-$flavor" --junitxml="$results/$flavor.xml" "$@" || rc=$?
    echo "[test] $flavor: $((SECONDS - start)) s"
    echo "$rc" > "$results/$flavor.rc"
}
pids=()
for flavor in "${flavors[@]}"; do
    rm -f "$results/$flavor.xml" "$results/$flavor.rc"
    if [[ ${LJBREAK_TEST_SERIAL:-0} == 1 ]]; then
        run_suite "$flavor" "$@" 2>&1 | tee "$results/$flavor.log"
    else
        echo "[test] $flavor: started, its log: $results/$flavor.log"
        run_suite "$flavor" "$@" > "$results/$flavor.log" 2>&1 &
        pids+=($!)
    fi
done
for pid in "${pids[@]}"; do wait "$pid" || true; done
for flavor in "${flavors[@]}"; do
    xml=$results/$flavor.xml
    [[ ${LJBREAK_TEST_SERIAL:-0} == 1 ]] || { echo "===== [test] $flavor: its log"; cat "$results/$flavor.log"; }
    rc=$(cat "$results/$flavor.rc" 2>/dev/null || echo 1)
    # Counts from the JUnit report; a missing report (pytest crashed) counts as nothing.
    read -r passed nfailed skipped < <(.venv/"$flavor"/bin/python - "$xml" <<'PY'
import sys
import xml.etree.ElementTree as ET
try:
    root = ET.parse(sys.argv[1]).getroot()
except (OSError, ET.ParseError):
    print(0, 0, 0)
    raise SystemExit
suites = [root] if root.tag == "testsuite" else root.iter("testsuite")
n = {k: 0 for k in ("tests", "failures", "errors", "skipped")}
for suite in suites:
    for k in n:
        n[k] += int(suite.get(k, 0))
print(n["tests"] - n["failures"] - n["errors"] - n["skipped"],
      n["failures"] + n["errors"], n["skipped"])
PY
)
    entry="$flavor $passed passed"
    if ((nfailed)); then entry+=" ($nfailed failed)"; fi
    summary+=("$entry")
    total_passed=$((total_passed + passed))
    total_failed=$((total_failed + nfailed))
    total_skipped=$((total_skipped + skipped))
    if ((rc == 5)); then
        echo "[test] $flavor: pytest collected no tests" >&2
        failed=1
    elif ((rc != 0)); then
        echo "[test] $flavor: pytest exited $rc" >&2
        failed=1
    elif ((passed == 0)); then
        echo "[test] $flavor: no test passed" >&2
        failed=1
    fi
done

printf -v line '%s, ' "${summary[@]}"
echo "ljbreak tests: ${line%, }"
echo "total: $total_passed passed, $total_failed failed, $total_skipped skipped"
exit "$failed"
