-- The bridge between a building (the simulator or a real building-management system) and the
-- controller. Each 30-minute slot the building writes one zone_state row per zone; the controller
-- answers with one setpoint row per zone and slot. Keys are (zone_id, slot_idx), so a retried
-- write never duplicates a row and a restarted writer never skips one. Times are integers:
-- *_unix_s in seconds since 1970-01-01 UTC, created_at_ms in milliseconds (wall clock).
-- MySQL/MariaDB flavour; migrations/sqlite holds the same schema for SQLite.

-- One row per thermal zone.
CREATE TABLE zone (
    zone_id       VARCHAR(64)  NOT NULL PRIMARY KEY,
    name          VARCHAR(255) NOT NULL,
    floor_area_m2 DOUBLE       NOT NULL,
    -- Who writes this zone's state: 'setpoint-sim' or the name of a building system.
    source        VARCHAR(64)  NOT NULL,
    created_at_ms BIGINT       NOT NULL
) ENGINE = InnoDB DEFAULT CHARSET = utf8mb4;

-- The zone's sensors at the start of a slot, and the energy of the slot before it.
CREATE TABLE zone_state (
    zone_id          VARCHAR(64) NOT NULL,
    slot_idx         BIGINT      NOT NULL,
    slot_start_unix_s BIGINT     NOT NULL,
    t_in_c           DOUBLE      NOT NULL,
    rh_in_pct        DOUBLE      NOT NULL,
    t_out_c          DOUBLE      NOT NULL,
    rh_out_pct       DOUBLE      NOT NULL,
    t_mrt_c          DOUBLE      NOT NULL,
    occupants        INT         NOT NULL,
    -- Energy of slot slot_idx - 1 (zero in the first row of a run).
    hvac_kwh         DOUBLE      NOT NULL,
    cooling_load_kwh DOUBLE      NOT NULL,
    heating_kwh      DOUBLE      NOT NULL,
    created_at_ms    BIGINT      NOT NULL,
    PRIMARY KEY (zone_id, slot_idx),
    KEY slot_idx_key (slot_idx),
    FOREIGN KEY (zone_id) REFERENCES zone (zone_id)
) ENGINE = InnoDB DEFAULT CHARSET = utf8mb4;

-- The set-points to apply during a slot.
CREATE TABLE setpoint (
    zone_id       VARCHAR(64) NOT NULL,
    slot_idx      BIGINT      NOT NULL,
    t_set_c       DOUBLE      NOT NULL,
    rh_set_pct    DOUBLE      NOT NULL,
    -- Who decided: a policy name and version, 'fallback', or 'simulator-hold' when the building
    -- timed out and kept the previous set-points.
    decided_by    VARCHAR(128) NOT NULL,
    -- 1 when the set-points are a fallback rather than the policy's own answer.
    is_fallback   INT         NOT NULL,
    created_at_ms BIGINT      NOT NULL,
    PRIMARY KEY (zone_id, slot_idx),
    KEY slot_idx_key (slot_idx),
    FOREIGN KEY (zone_id) REFERENCES zone (zone_id)
) ENGINE = InnoDB DEFAULT CHARSET = utf8mb4;

-- The simulator's private restart point: the full zone state at the start of slot_idx, written in
-- the same transaction as that slot's zone_state row. Building systems do not use it.
CREATE TABLE sim_checkpoint (
    zone_id       VARCHAR(64) NOT NULL PRIMARY KEY,
    slot_idx      BIGINT      NOT NULL,
    state_json    VARCHAR(4096) NOT NULL,
    created_at_ms BIGINT      NOT NULL,
    FOREIGN KEY (zone_id) REFERENCES zone (zone_id)
) ENGINE = InnoDB DEFAULT CHARSET = utf8mb4;
