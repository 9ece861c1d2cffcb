#!/usr/bin/env bash
# The project's tests, after whatever set-up they need (the venv with libtorch; quick when
# already there): formatting, lints, the architecture checks, and every unit and integration test
# against SQLite and the MariaDB/MySQL server of SETPOINT_TEST_MYSQL_URL (default
# mysql://root@127.0.0.1:3306/test), then the API fuzzing of scripts/fuzz-api.sh (schemathesis,
# at least 1,000 cases with and without the token; any 5xx or schema violation fails).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --no-build
# shellcheck source=scripts/env.sh
source scripts/env.sh
export SETPOINT_REQUIRE_MYSQL="${SETPOINT_REQUIRE_MYSQL:-1}"
if command -v docker-compose >/dev/null 2>&1; then
    docker-compose -f docker-compose.yml config -q
fi
cargo fmt --all --check
scripts/check-architecture.sh
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo test --workspace --locked
scripts/fuzz-api.sh
