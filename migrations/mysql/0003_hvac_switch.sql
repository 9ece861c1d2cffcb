-- The HVAC switch of a set-point row: 1 (the default, and every row written before this
-- migration) when the HVAC tracks t_set_c / rh_set_pct during the slot; 0 when it is off (no
-- fan, no coil) and the zone floats, as a set-back schedule or a policy with an off action asks.
-- The set-point columns of an off row hold the set-points the HVAC would track, for the record.
-- MySQL/MariaDB flavour; migrations/sqlite holds the same schema for SQLite.
ALTER TABLE setpoint ADD COLUMN hvac_on INT NOT NULL DEFAULT 1;
