#!/usr/bin/env bash
# API fuzzing: schemathesis against openapi.yaml and a real `setpoint serve` (dev build unless
# SETPOINT_BIN names a binary) over a fresh SQLite database, once without the bearer token and
# once with it, with every check (server errors, status codes, content types, response schemas,
# acceptance of valid and rejection of invalid data, unsupported methods, ignored auth).
# Fails on any 5xx, schema violation or other check failure, or when a run tests fewer than
# FUZZ_MIN_CASES cases (1000).
#
#   scripts/fuzz-api.sh                     both runs, FUZZ_EXAMPLES (120) examples per operation
#   FUZZ_SEED=7 scripts/fuzz-api.sh         another seed (default 1, for reproducible runs)
set -euo pipefail
cd "$(dirname "$0")/.."
examples="${FUZZ_EXAMPLES:-120}"
seed="${FUZZ_SEED:-1}"
min_cases="${FUZZ_MIN_CASES:-1000}"
if [ -z "${SCHEMATHESIS:-}" ]; then
    scripts/setup.sh --no-build --with-fuzz
    SCHEMATHESIS=.venv/bin/st
fi
# shellcheck source=scripts/env.sh
source scripts/env.sh
bin="${SETPOINT_BIN:-}"
if [ -z "$bin" ]; then
    cargo build -p setpoint --bin setpoint --locked
    bin=target/debug/setpoint
fi

work="$(mktemp -d)"
server=""
cleanup() {
    if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
    rm -rf "$work"
}
trap cleanup EXIT
port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
token="fuzz-$(python3 -c 'import secrets; print(secrets.token_hex(16))')"
mkdir -p "$work/policies"
SETPOINT_DATABASE_URL="sqlite://$work/fuzz.db" \
SETPOINT_LISTEN="127.0.0.1:$port" \
SETPOINT_API_TOKEN="$token" \
SETPOINT_POLICY_DIRS="[\"$work/policies\"]" \
SETPOINT_JOBS_DIR="$work/policies/jobs" \
SETPOINT_MAX_JOBS_KEPT=3 \
RUST_LOG="${RUST_LOG:-warn}" \
    "$bin" serve >"$work/serve.log" 2>&1 &
server=$!
healthy() { python3 -c "import urllib.request, sys; urllib.request.urlopen(sys.argv[1], timeout=2)" "http://127.0.0.1:$port/health" 2>/dev/null; }
for _ in $(seq 1 150); do
    if healthy; then break; fi
    sleep 0.2
done
healthy || { cat "$work/serve.log"; echo "fuzz-api: the service did not start" >&2; exit 1; }

status=0
for auth in without with; do
    headers=()
    if [ "$auth" = with ]; then headers=(-H "Authorization: Bearer $token"); fi
    report="$work/report-$auth.json"
    echo "fuzz-api: schemathesis $auth the token ($examples examples per operation, seed $seed)"
    if ! "$SCHEMATHESIS" --config-file scripts/schemathesis.toml run openapi.yaml \
        --url "http://127.0.0.1:$port" --checks all --max-examples "$examples" --seed "$seed" \
        --workers 2 --request-timeout 15 --report json --report-json-path "$report" \
        --warnings off "${headers[@]}"; then
        status=1
    fi
    if [ -f "$report" ]; then
        python3 - "$report" "$min_cases" "$auth" <<'PY' || status=1
import json, sys
report, minimum, auth = json.load(open(sys.argv[1])), int(sys.argv[2]), sys.argv[3]
cases = report.get("test_cases") or {}
total = cases.get("generated")
print(f"fuzz-api: {auth} the token: {json.dumps(cases)}")
if total is None or total < minimum:
    sys.exit(f"fuzz-api: {total} cases, fewer than {minimum}")
PY
    else
        echo "fuzz-api: no report from schemathesis" >&2
        status=1
    fi
done
if grep -q "panicked" "$work/serve.log"; then
    echo "fuzz-api: the service panicked:" >&2
    grep -A5 "panicked" "$work/serve.log" >&2
    status=1
fi
kill -0 "$server" 2>/dev/null || { echo "fuzz-api: the service died" >&2; status=1; }
exit "$status"
