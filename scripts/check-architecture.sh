#!/usr/bin/env bash
# The architecture checks: the dependency boundaries that ARCHITECTURE.md states, enforced so that
# they cannot erode unnoticed. Run from anywhere in the repository; scripts/test.sh runs it.
#
# Sections, one function per check, each run by run_check right after its definition:
#   1. The physics of setpoint-sim stands alone: without its default features (without `bridge`)
#      the crate depends on none of sqlx, tokio, axum, tch (nor on their sub-crates), and its
#      library builds with the lock file as it is.
#
# To add a section: write check_* functions below the last section and call run_check on each.
# A check reports a broken boundary with fail, which names what crossed it and exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."

fail() {
    printf 'check-architecture: FAILED: %s\n' "$*" >&2
    exit 1
}

run_check() {
    printf 'check-architecture: %s\n' "$1"
    "$1"
}

trap 'status=$?; if ((status == 0)); then printf "check-architecture: all checks passed\n"; fi' EXIT

# Section 1: the physics of setpoint-sim stands alone --------------------------------------------

# The crates that must never enter the physics: the async runtime, the database layer, the HTTP
# server and the tensor library. Each counts with its family (sqlx-core, tokio-macros, axum-core).
SIM_PHYSICS_FORBIDDEN=(sqlx tokio axum tch torch-sys)

check_sim_physics_has_no_io_dependencies() {
    local tree
    tree="$(cargo tree -p setpoint-sim --no-default-features -e normal --prefix none --locked)" ||
        fail "cargo tree -p setpoint-sim --no-default-features failed (see above)"
    local crate members found=()
    for crate in "${SIM_PHYSICS_FORBIDDEN[@]}"; do
        members="$(grep -Eo "^${crate}(-[A-Za-z0-9_-]+)? v" <<<"$tree" | cut -d' ' -f1 | sort -u | tr '\n' ' ')" || true
        if [[ -n "$members" ]]; then
            found+=("$crate")
            printf '\n%s (found: %s) reaches setpoint-sim without default features through:\n' \
                "$crate" "${members% }" >&2
            # The path from the first member of the family (the crate itself when present).
            cargo tree -p setpoint-sim --no-default-features -e normal --locked -i "${members%% *}" >&2 || true
        fi
    done
    if ((${#found[@]} > 0)); then
        fail "setpoint-sim without default features depends on ${found[*]}; the physics (weather," \
            "building, psychro, solar, thermal, hvac, env, simulate) must build without them:" \
            "make the dependency optional and put the code that needs it behind the 'bridge' feature"
    fi
}
run_check check_sim_physics_has_no_io_dependencies

check_sim_physics_builds_alone() {
    cargo check -p setpoint-sim --no-default-features --lib --locked ||
        fail "setpoint-sim's library does not build without default features" \
            "(cargo check -p setpoint-sim --no-default-features --lib --locked): physics code uses" \
            "a module or crate of the 'bridge' feature"
}
run_check check_sim_physics_builds_alone
