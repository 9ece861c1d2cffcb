-- The controller's work queue: the key of every zone_state row that has no setpoint row yet, kept
-- by triggers, so that finding new work costs O(pending rows) whatever the history's length and
-- whatever order the rows arrive in (late writers, a second run, zones that join later).
-- A building system needs no change: inserting its zone_state rows fills the queue, and any
-- setpoint row (the controller's answer or the building's own hold row) empties it.
-- MySQL/MariaDB flavour; migrations/sqlite holds the same schema for SQLite. Creating the
-- triggers needs the TRIGGER privilege (and, with binary logging, SUPER or
-- log_bin_trust_function_creators).
CREATE TABLE zone_state_pending (
    slot_idx BIGINT      NOT NULL,
    zone_id  VARCHAR(64) NOT NULL,
    PRIMARY KEY (slot_idx, zone_id)
) ENGINE = InnoDB DEFAULT CHARSET = utf8mb4;

-- Rows written before this migration that are still unanswered.
INSERT INTO zone_state_pending (slot_idx, zone_id)
SELECT s.slot_idx, s.zone_id
FROM zone_state s LEFT JOIN setpoint p ON p.zone_id = s.zone_id AND p.slot_idx = s.slot_idx
WHERE p.zone_id IS NULL;

CREATE TRIGGER zone_state_enqueue AFTER INSERT ON zone_state FOR EACH ROW
    INSERT IGNORE INTO zone_state_pending (slot_idx, zone_id) VALUES (NEW.slot_idx, NEW.zone_id);

CREATE TRIGGER setpoint_dequeue AFTER INSERT ON setpoint FOR EACH ROW
    DELETE FROM zone_state_pending WHERE slot_idx = NEW.slot_idx AND zone_id = NEW.zone_id;
