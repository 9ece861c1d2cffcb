openapi: 3.1.0
info:
  title: setpoint controller service
  version: 0.1.0
  description: |
    Policy inference, comfort predictions, training jobs and the bridge's zones. Endpoints that
    change anything (training, policy swap) need `Authorization: Bearer <token>` (the service's
    `api_token`, or `SETPOINT_API_TOKEN`). Invalid input is answered with 422 and an `Error` body
    that names the field. Response objects carry exactly the properties documented here (a test
    checks every answer it can provoke against these schemas, and schemathesis fuzzes the service
    against them). An optional property given as `null` is treated as absent. A method a path does
    not list is answered 405, with or without a token. A request body over the configured limit
    (`http.body_limit_bytes`, 256 KiB by default) is answered 413 with an `Error` body, chunked or
    not. A connection that does not send a request's headers within `http.header_read_timeout_ms`
    (5 s) is closed.
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error, message]
      properties:
        error: {type: string, enum: [invalid_input, unauthorized, not_found, conflict, too_large, unavailable, internal]}
        message: {type: string}
        field: {type: string, description: "The offending field, for invalid_input."}
    SetpointRequest:
      type: object
      additionalProperties: false
      required: [t_in, rh_in, t_out, rh_out]
      properties:
        t_in: {type: number, minimum: -10, maximum: 60, description: "Indoor air temperature, °C"}
        rh_in: {type: number, minimum: 0, maximum: 100, description: "Indoor relative humidity, %"}
        t_out: {type: number, minimum: -60, maximum: 60, description: "Outdoor temperature, °C"}
        rh_out: {type: number, minimum: 0, maximum: 100, description: "Outdoor relative humidity, %"}
        hour_of_day: {type: [number, "null"], minimum: 0, maximum: 24, description: "For policies that use it"}
        occupants: {type: [number, "null"], minimum: 0, maximum: 100000, description: "For policies that use it"}
        workday: {type: [boolean, "null"], description: "Whether the day is a working day of the occupancy schedule (Monday to Friday), for policies that use it"}
        t_mrt: {type: [number, "null"], minimum: -10, maximum: 60, description: "Mean radiant temperature, °C, for policies that use it"}
        zone:
          type: [string, "null"]
          minLength: 1
          maxLength: 64
          description: >-
            1 to 64 characters (Unicode code points). Applies the per-slot change limit
            (control.max_t_change_per_slot_k, control.max_rh_change_per_slot_pct) against this
            zone's previous answer through the API, and so needs the bearer token (401 without
            it). The service remembers the last answer of at most http.max_api_zones zones
            (10,000), forgetting the least recently answered first. These zones are the API's
            own: the bridge loop keeps its own memory of the database's zones, which no request
            can move.
    SetpointResponse:
      type: object
      required: [t_set, rh_set, hvac_on, comfort, comfort_model, policy]
      properties:
        t_set: {type: number, description: "Temperature set-point, °C"}
        rh_set: {type: number, description: "Relative-humidity set-point, %"}
        hvac_on: {type: boolean, description: "Whether the HVAC should run; false when the policy switches it off (a policy trained with an off action), the set-points then being what it would track"}
        comfort:
          type: [number, "null"]
          minimum: -3
          maximum: 3
          description: >-
            Predicted thermal sensation at the current conditions on the seven-point scale,
            clamped to −3..+3 (PMV extrapolates beyond ±3 in extreme conditions, where it no
            longer stands for a vote); null if the model gave no finite value
        comfort_model: {type: string}
        policy:
          type: object
          required: [name, version]
          properties:
            name: {type: string, description: "`fixed` when no trained policy is active, `fallback` when inference failed"}
            version: {type: string}
        zone: {type: string}
    ComfortRequest:
      type: object
      additionalProperties: false
      required: [ta, rh]
      properties:
        ta: {type: number, minimum: -20, maximum: 60, description: "Air temperature, °C"}
        rh: {type: number, minimum: 0, maximum: 100, description: "Relative humidity, %"}
        tr: {type: [number, "null"], minimum: -20, maximum: 80, description: "Mean radiant temperature, °C (default the air temperature)"}
        vel: {type: [number, "null"], minimum: 0, maximum: 5, description: "Relative air speed, m/s (default 0.1)"}
        met: {type: [number, "null"], minimum: 0.5, maximum: 6, description: "Metabolic rate, met (default 1.1)"}
        clo: {type: [number, "null"], minimum: 0, maximum: 3, description: "Clothing, clo (default 0.5)"}
        t_out: {type: [number, "null"], minimum: -60, maximum: 60, description: "Outdoor air temperature, °C; required (422 without it) when the comfort network takes it"}
        rh_out: {type: [number, "null"], minimum: 0, maximum: 100, description: "Outdoor relative humidity, %; required (422 without it) when the comfort network takes it"}
        allow_out_of_range:
          type: boolean
          default: false
          description: >-
            Compute PMV outside the ISO 7730:2005 ranges. Without it, inputs outside them are
            answered 422 naming the input: ta 10..30 °C, tr 10..40 °C, vel 0..1 m/s,
            met 0.8..4, clo 0..2, and the water-vapour pressure of ta and rh 0..2700 Pa (rh
            above about 64 % at 30 °C), a limit across two fields that this schema cannot state.
    ComfortResponse:
      type: object
      required: [sensation, pmv, ppd, inputs]
      properties:
        sensation: {type: [number, "null"], description: "The comfort network's prediction; null without a network"}
        in_support: {type: [boolean, "null"], description: "Whether the inputs lie in the comfort network's training support (per-input 0.5–99.5 % ranges and the 5th-nearest-neighbour distance test of docs/comfort.md); false means the sensation is an extrapolation; null without a network or when its file records no support"}
        pmv: {type: number, description: "Fanger's PMV; unbounded (beyond ±3 only with allow_out_of_range)"}
        ppd: {type: number, minimum: 5, maximum: 100, description: "Predicted percentage dissatisfied, %"}
        inputs: {$ref: "#/components/schemas/ComfortInputs"}
    ComfortInputs:
      type: object
      description: The inputs the prediction used, defaults filled in
      required: [ta_c, tr_c, rh_pct, vel_m_s, met, clo]
      properties:
        ta_c: {type: number, description: "Air temperature, °C"}
        tr_c: {type: number, description: "Mean radiant temperature, °C"}
        rh_pct: {type: number, description: "Relative humidity, %"}
        vel_m_s: {type: number, description: "Relative air speed, m/s"}
        met: {type: number, description: "Metabolic rate, met"}
        clo: {type: number, description: "Clothing, clo"}
        t_out_c: {type: number, description: "Outdoor air temperature, °C; only when the request gave it"}
        rh_out_pct: {type: number, description: "Outdoor relative humidity, %; only when the request gave it"}
    PolicyInfo:
      type: object
      required: [name, version, kind, features]
      properties:
        name: {type: string}
        version: {type: string}
        kind: {type: string, enum: [fixed, ddpg, dqn, qlearning, sarsa]}
        features: {type: array, items: {type: string}}
    PolicyList:
      type: object
      required: [active, available]
      properties:
        active: {$ref: "#/components/schemas/PolicyInfo"}
        available:
          type: array
          items:
            type: object
            required: [name, kind]
            properties:
              name: {type: string, description: "The name to pass to PUT /policies/active"}
              kind: {type: string}
              path: {type: string, description: "Where it is stored on the server; only with the bearer token, and absent for the built-in rule"}
              seed: {type: integer, minimum: 0, description: "Provenance: the seed it was trained with (from its problem.json; absent for the built-in rule)"}
              comfort: {type: string, description: "Provenance: the comfort model of its reward"}
              features: {type: array, items: {type: string}, description: "Provenance: the optional state features it observes beyond the paper's four"}
              training_hours: {type: number, minimum: 0, description: "Provenance: simulated hours it was trained for (its training curve's last line; a slot is half an hour)"}
              episodes: {type: integer, minimum: 0, description: "Provenance: episodes it was trained for"}
              selection_score: {type: number, description: "Provenance: the deployed policy's selection score, its mean greedy return per validation (training) day (from selection.json; absent when no check was made)"}
              selection_episode: {type: integer, minimum: 0, description: "Provenance: the episode after which the deployed policy was scored and chosen"}
              validation_days: {type: integer, minimum: 0, description: "Provenance: validation days each selection check scored"}
              expected_energy_saving_pct: {type: number, description: "Electricity it saved against the fixed rule on test days of its problem, in simulation, % (from evaluation.json; see GET /savings)"}
    TrainingRequest:
      type: object
      additionalProperties: false
      required: [agent]
      properties:
        agent: {type: string, enum: [ddpg, dqn, qlearning, sarsa]}
        hours: {type: [number, "null"], minimum: 1, maximum: 100000, default: 10000, description: "Simulated training hours"}
        beta: {type: [number, "null"], minimum: 0, maximum: 10, default: 0.05, description: "Weight of electricity in the reward, per kWh"}
        threshold: {type: [number, "null"], minimum: 0, maximum: 3, default: 0.5, description: "Comfort threshold D, in sensation units"}
        seed: {type: [integer, "null"], minimum: 0, maximum: 9007199254740991, default: 0}
        comfort: {type: [string, "null"], enum: [bayesian_net, pmv, null], default: bayesian_net, description: "Comfort model of the reward"}
    TrainingJobRequest:
      type: object
      description: What a job trains, every default filled in
      required: [agent, hours, beta, threshold, seed, comfort]
      properties:
        agent: {type: string, enum: [ddpg, dqn, qlearning, sarsa]}
        hours: {type: number}
        beta: {type: number}
        threshold: {type: number}
        seed: {type: integer, minimum: 0}
        comfort: {type: string}
    TrainingJob:
      type: object
      required: [id, state, request, episode, slots, total_slots, last_return, moving_avg_return, best_moving_avg_return, created_at_ms, started_at_ms, finished_at_ms, error, policy_dir]
      properties:
        id: {type: integer}
        state: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        request: {$ref: "#/components/schemas/TrainingJobRequest"}
        episode: {type: integer}
        slots: {type: integer}
        total_slots: {type: integer}
        last_return: {type: [number, "null"]}
        moving_avg_return: {type: [number, "null"]}
        best_moving_avg_return: {type: [number, "null"]}
        created_at_ms: {type: integer}
        started_at_ms: {type: [integer, "null"]}
        finished_at_ms: {type: [integer, "null"]}
        error: {type: [string, "null"]}
        policy_dir: {type: string}
    TrainingJobDetail:
      type: object
      description: A job's status (as TrainingJob) with its reward curve
      required: [id, state, request, episode, slots, total_slots, last_return, moving_avg_return, best_moving_avg_return, created_at_ms, started_at_ms, finished_at_ms, error, policy_dir, reward_curve]
      properties:
        id: {type: integer}
        state: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        request: {$ref: "#/components/schemas/TrainingJobRequest"}
        episode: {type: integer}
        slots: {type: integer}
        total_slots: {type: integer}
        last_return: {type: [number, "null"]}
        moving_avg_return: {type: [number, "null"]}
        best_moving_avg_return: {type: [number, "null"]}
        created_at_ms: {type: integer}
        started_at_ms: {type: [integer, "null"]}
        finished_at_ms: {type: [integer, "null"]}
        error: {type: [string, "null"]}
        policy_dir: {type: string}
        reward_curve: {$ref: "#/components/schemas/TrainingRewardCurve"}
    TrainingRewardCurve:
      type: object
      description: >-
        A job's reward curve. The service keeps every episode; at most 500 are sent, sampled evenly
        (the first and the last always), so every episode is sent while there are no more than 500.
      required: [episodes, points]
      properties:
        episodes: {type: integer, minimum: 0, description: "Episodes completed"}
        points:
          type: array
          maxItems: 500
          items: {$ref: "#/components/schemas/TrainingCurvePoint"}
    TrainingCurvePoint:
      type: object
      required: [episode, slots, episode_return, moving_avg_return]
      properties:
        episode: {type: integer, minimum: 1, description: "Episodes completed at its end (1-based)"}
        slots: {type: integer, minimum: 0, description: "Slots trained at its end"}
        episode_return: {type: number, description: "The episode's return"}
        moving_avg_return: {type: number, description: "Moving average of the last 20 returns"}
    Health:
      type: object
      required: [status, down, uptime_s, database, policy, comfort_model, version]
      properties:
        status: {type: string, enum: [ok, degraded]}
        down: {type: array, items: {type: string, enum: [database]}, description: "The dependencies that are down; empty when healthy"}
        uptime_s: {type: number, description: "Seconds since start-up"}
        database:
          type: object
          required: [backend, reachable]
          properties:
            backend: {type: string, enum: [mysql, sqlite]}
            reachable: {type: boolean, description: "Whether SELECT 1 succeeded within 800 ms (or http.database_timeout_ms, when shorter)"}
            error: {type: string, description: "What went wrong, when unreachable"}
        policy: {type: string, description: "The active policy as name@version"}
        comfort_model: {type: string, description: "The comfort model answering predictions"}
        version: {type: string, description: "The service's version"}
    Zone:
      type: object
      required: [zone_id, name, floor_area_m2, source]
      properties:
        zone_id: {type: string}
        name: {type: string}
        floor_area_m2: {type: number, description: "Conditioned floor area, m²"}
        source: {type: string, description: "Who writes the zone's state (setpoint-sim or a building system)"}
    ZoneState:
      type: object
      description: The sensors of a zone at the start of a slot
      required: [zone_id, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, t_out_c, rh_out_pct, t_mrt_c, occupants, hvac_kwh, cooling_load_kwh, heating_kwh, created_at_ms]
      properties:
        zone_id: {type: string}
        slot_idx: {type: integer, description: "30-minute slots since the run's origin"}
        slot_start_unix_s: {type: integer, description: "Start of the slot, seconds since the Unix epoch (UTC)"}
        t_in_c: {type: number, description: "Indoor air temperature, °C"}
        rh_in_pct: {type: number, description: "Indoor relative humidity, %"}
        t_out_c: {type: number, description: "Outdoor temperature, °C"}
        rh_out_pct: {type: number, description: "Outdoor relative humidity, %"}
        t_mrt_c: {type: number, description: "Mean radiant temperature, °C"}
        occupants: {type: integer, description: "People present"}
        hvac_kwh: {type: number, description: "HVAC electricity of the previous slot, kWh"}
        cooling_load_kwh: {type: number, description: "Cooling-coil load of the previous slot, kWh thermal"}
        heating_kwh: {type: number, description: "Heating of the previous slot, kWh thermal"}
        created_at_ms: {type: integer, description: "When the row was written, ms since the Unix epoch"}
    ZoneSetpoint:
      type: object
      description: The set-points of a zone for a slot
      required: [zone_id, slot_idx, t_set_c, rh_set_pct, decided_by, is_fallback, hvac_on, created_at_ms]
      properties:
        zone_id: {type: string}
        slot_idx: {type: integer, description: "The slot the set-points apply to"}
        t_set_c: {type: number, description: "Temperature set-point, °C"}
        rh_set_pct: {type: number, description: "Relative-humidity set-point, %"}
        decided_by: {type: string, description: "A policy's name@version, fallback, or simulator-hold"}
        is_fallback: {type: boolean}
        hvac_on: {type: boolean, description: "Whether the HVAC runs during the slot; false when it is off (no fan, no coil) and the zone floats, the set-points then being what it would track"}
        created_at_ms: {type: integer, description: "When the row was written, ms since the Unix epoch"}
    FleetZone:
      type: object
      description: >-
        One zone at a glance. The state fields are null before the zone's first state row, the
        set-point fields before its first set-point row.
      required: [zone_id, name, floor_area_m2, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, t_out_c, rh_out_pct, occupants, setpoint_slot_idx, t_set_c, rh_set_pct, decided_by, hvac_on, sensation, ppd, energy_today_kwh, state_age_s, stale, fallback]
      properties:
        zone_id: {type: string}
        name: {type: string}
        floor_area_m2: {type: number, description: "Conditioned floor area, m²"}
        slot_idx: {type: [integer, "null"], description: "Slot of the newest state row"}
        slot_start_unix_s: {type: [integer, "null"], description: "Its start, Unix seconds"}
        t_in_c: {type: [number, "null"], description: "Indoor air temperature, °C"}
        rh_in_pct: {type: [number, "null"], description: "Indoor relative humidity, %"}
        t_out_c: {type: [number, "null"], description: "Outdoor temperature, °C"}
        rh_out_pct: {type: [number, "null"], description: "Outdoor relative humidity, %"}
        occupants: {type: [integer, "null"], description: "People present"}
        setpoint_slot_idx: {type: [integer, "null"], description: "Slot of the newest set-point row"}
        t_set_c: {type: [number, "null"], description: "Temperature set-point in force, °C"}
        rh_set_pct: {type: [number, "null"], description: "Humidity set-point in force, %"}
        decided_by: {type: [string, "null"], description: "A policy's name@version, fallback (with a reason), or simulator-hold"}
        hvac_on: {type: [boolean, "null"], description: "Whether the HVAC runs in the newest set-point row's slot (false: switched off by the policy)"}
        sensation: {type: [number, "null"], description: "The comfort model's predicted sensation at the newest state, -3..+3"}
        ppd: {type: [number, "null"], description: "ISO 7730 predicted percentage of dissatisfied at the newest state, %"}
        energy_today_kwh: {type: number, description: "HVAC electricity since the local midnight (bridge.utc_offset_h) of the fleet's newest slot, kWh"}
        state_age_s: {type: [number, "null"], description: "Seconds since the newest state row was written"}
        stale: {type: boolean, description: "No state row yet, or the newest lags the fleet's by stale_after_slots (or is older than bridge.stale_after_s when set)"}
        fallback: {type: boolean, description: "The set-points in force are a fallback or a simulator hold, not the policy's answer"}
    Fleet:
      type: object
      required: [generated_at_ms, newest_slot_idx, day_start_unix_s, stale_after_slots, comfort_model, zones]
      properties:
        generated_at_ms: {type: integer, description: "When the answer was made, ms since the Unix epoch"}
        newest_slot_idx: {type: [integer, "null"], description: "The newest slot of any zone; null before the first state row"}
        day_start_unix_s: {type: [integer, "null"], description: "Local midnight of the newest slot, Unix seconds: the start of energy_today_kwh"}
        stale_after_slots: {type: integer, description: "A zone whose newest slot lags the fleet's by this many slots is stale"}
        comfort_model: {type: string, description: "The comfort model behind sensation"}
        zones: {type: array, items: {$ref: "#/components/schemas/FleetZone"}, description: "Every zone, by id"}
    HistoryPoint:
      type: object
      description: One slot, or the mean of a bucket of consecutive slots
      required: [slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, t_out_c, rh_out_pct, occupants, occupied, t_set_c, rh_set_pct, fallback, hvac_kwh, sensation, ppd, rh_limit_pct]
      properties:
        slot_idx: {type: integer, description: "The (first) slot"}
        slot_start_unix_s: {type: integer, description: "Its start, Unix seconds"}
        t_in_c: {type: number, description: "Indoor air temperature at the start of the slot, °C"}
        rh_in_pct: {type: number, description: "Indoor relative humidity, %"}
        t_out_c: {type: number, description: "Outdoor temperature, °C"}
        rh_out_pct: {type: number, description: "Outdoor relative humidity, %"}
        occupants: {type: number, description: "People present (the mean over a bucket)"}
        occupied: {type: boolean, description: "Whether anyone was present (in any slot of a bucket)"}
        t_set_c: {type: [number, "null"], description: "Temperature set-point of the slot, °C; null before it is answered"}
        rh_set_pct: {type: [number, "null"], description: "Humidity set-point of the slot, %; null before it is answered"}
        fallback: {type: boolean, description: "Whether the set-points (of any slot of a bucket) were a fallback or a hold"}
        hvac_kwh: {type: [number, "null"], description: "HVAC electricity the slot used, kWh per slot; null until the next state row, which carries it"}
        sensation: {type: [number, "null"], description: "Predicted sensation at the start of the slot, -3..+3"}
        ppd: {type: [number, "null"], description: "ISO 7730 PPD at the start of the slot, %"}
        rh_limit_pct: {type: number, description: "The highest indoor RH within the humidity limit (control.humidity_limit) at t_in_c, %"}
    MeasuredController:
      type: object
      description: One decider's slots in this run, measured
      required: [decided_by, active, fixed_rule, zones, zone_slots, hvac_kwh, kwh_per_zone_day, occupied_slots, mean_abs_sensation, occupied_discomfort_share, mean_ppd]
      properties:
        decided_by: {type: string, description: "Who decided the slots (setpoint.decided_by): a policy's name@version, fallback..., simulator-hold"}
        active: {type: boolean, description: "It is the active policy"}
        fixed_rule: {type: boolean, description: "It is the fixed rule (fixed@...)"}
        zones: {type: integer, minimum: 0, description: "Zones it decided at least one counted slot of"}
        zone_slots: {type: integer, minimum: 0, description: "Zone-slots it decided whose next state row has arrived"}
        hvac_kwh: {type: number, description: "HVAC electricity of those slots (each carried by the next state row), kWh"}
        kwh_per_zone_day: {type: number, description: "HVAC electricity per zone-day (48 zone-slots), kWh"}
        occupied_slots: {type: integer, minimum: 0, description: "Of them, slots with people present at their end"}
        mean_abs_sensation: {type: [number, "null"], description: "Mean |sensation| at the end of the occupied slots (the service's comfort model)"}
        occupied_discomfort_share: {type: [number, "null"], minimum: 0, maximum: 1, description: "Share of the occupied slots with |sensation| above comfort_threshold"}
        mean_ppd: {type: [number, "null"], description: "Mean ISO 7730 PPD at the end of the occupied slots, %"}
    ExpectedFigures:
      type: object
      description: One controller's figures over the simulated test days
      required: [hvac_kwh, kwh_per_day, mean_abs_comfort, occupied_violation_share, mean_ppd, mean_reward]
      properties:
        hvac_kwh: {type: number, description: "HVAC electricity over the test days, kWh"}
        kwh_per_day: {type: number, description: "HVAC electricity per day, kWh"}
        mean_abs_comfort: {type: number, description: "Mean |sensation| over the slots the comfort term counts"}
        occupied_violation_share: {type: number, minimum: 0, maximum: 1, description: "Share of occupied slots with |sensation| above the threshold"}
        mean_ppd: {type: number, description: "Mean PPD over occupied slots, %"}
        mean_reward: {type: number, description: "Mean return per day under the policy's reward"}
    Savings:
      type: object
      required: [generated_at_ms, active_policy, comfort_model, comfort_threshold, measured, expected, expected_unavailable]
      properties:
        generated_at_ms: {type: integer, description: "When the answer was made, ms since the Unix epoch"}
        active_policy: {type: string, description: "The active policy, name@version"}
        comfort_model: {type: string, description: "The comfort model behind the measured sensation"}
        comfort_threshold: {type: number, description: "Comfortable when |sensation| <= this"}
        measured:
          type: array
          description: What the fleet did in this run, one entry per decider, the most slots first
          items: {$ref: "#/components/schemas/MeasuredController"}
        expected:
          type: [object, "null"]
          description: >-
            Null when there is none to show (see expected_unavailable). The active policy and the fixed rule simulated on the same test days of the problem the
            policy was trained on, recorded at the end of its training (evaluation.json). A paired
            comparison of the simulated building, not a measurement of this fleet.
          required: [policy, test_days, fixed_t_set_c, fixed_rh_set_pct, threshold, comfort_model, policy_figures, fixed_figures, energy_saving_pct]
          properties:
            policy: {type: string, description: "The policy, name@version"}
            test_days: {type: integer, minimum: 1, description: "Test days simulated (the first ones in calendar order), the same for both"}
            fixed_t_set_c: {type: number, description: "The fixed rule's temperature set-point, °C"}
            fixed_rh_set_pct: {type: number, description: "The fixed rule's humidity set-point, %"}
            threshold: {type: number, description: "The comfort threshold D of the policy's problem"}
            comfort_model: {type: [string, "null"], description: "The comfort model of the policy's problem"}
            policy_figures: {$ref: "#/components/schemas/ExpectedFigures"}
            fixed_figures: {$ref: "#/components/schemas/ExpectedFigures"}
            energy_saving_pct: {type: number, description: "Electricity saved against the fixed rule, % of the rule's (negative: the policy uses more)"}
        expected_unavailable: {type: [string, "null"], description: "Why expected is null"}
    HistoryWindow:
      type: object
      description: A zone's slots over a window, oldest first, averaged into buckets when longer than max_points
      required: [from, to, window_slots, bucket_slots, comfort_threshold, comfort_model, utc_offset_h, points]
      properties:
        from: {type: [integer, "null"], description: "The window's start as asked, Unix seconds; null when open"}
        to: {type: [integer, "null"], description: "The window's end as asked, Unix seconds; null when open"}
        window_slots: {type: integer, description: "Slots with a state row in the window"}
        bucket_slots: {type: integer, minimum: 1, description: "Consecutive slots averaged into each point (1: every slot is a point)"}
        comfort_threshold: {type: number, description: "The comfort threshold D: comfortable when the sensation is within ±D"}
        comfort_model: {type: string, description: "The comfort model behind sensation"}
        utc_offset_h: {type: number, description: "The building's offset from UTC, hours (bridge.utc_offset_h): the clock the charts label"}
        points: {type: array, items: {$ref: "#/components/schemas/HistoryPoint"}}
  responses:
    TooLarge:
      description: The body is larger than http.body_limit_bytes
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Invalid:
      description: Invalid input; the body names the field
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unauthorized:
      description: Missing or wrong bearer token
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotFound:
      description: No such resource
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Conflict:
      description: The request conflicts with the resource's state
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unavailable:
      description: The database failed or did not answer within http.database_timeout_ms (2 s)
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
paths:
  /setpoint:
    post:
      summary: Set-points for one zone from the active policy
      requestBody:
        required: true
        content: {application/json: {schema: {$ref: "#/components/schemas/SetpointRequest"}}}
      responses:
        "200":
          description: "The set-points, clamped to the configured bounds, the per-slot change limits and the humidity limit (control.humidity_limit: 0.012 kg/kg and 65 % RH at the temperature set-point, less a margin of 1 % RH)"
          content: {application/json: {schema: {$ref: "#/components/schemas/SetpointResponse"}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
  /setpoint/batch:
    post:
      summary: Set-points for many zones in one request
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [requests]
              properties:
                requests: {type: array, minItems: 1, maxItems: 1000, description: "At most http.max_batch (1,000)", items: {$ref: "#/components/schemas/SetpointRequest"}}
      responses:
        "200":
          description: One answer per request, in order
          content:
            application/json:
              schema:
                type: object
                required: [results]
                properties:
                  results: {type: array, items: {$ref: "#/components/schemas/SetpointResponse"}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
  /comfort/predict:
    post:
      summary: The comfort network's sensation with PMV and PPD
      requestBody:
        required: true
        content: {application/json: {schema: {$ref: "#/components/schemas/ComfortRequest"}}}
      responses:
        "200":
          description: Predictions
          content: {application/json: {schema: {$ref: "#/components/schemas/ComfortResponse"}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
  /training:
    get:
      summary: Every training job of this process
      responses:
        "200":
          description: Jobs, oldest first
          content:
            application/json:
              schema:
                type: object
                required: [jobs]
                properties:
                  jobs: {type: array, items: {$ref: "#/components/schemas/TrainingJob"}}
    post:
      summary: Start a training job (queued behind running ones)
      description: >-
        A finished job saves the greedy policy that scored best on 36 training days, checked every
        10 episodes from episode 100 and at the end; a cancelled one saves its last policy, so that
        training can resume from it.
      security: [{bearer: []}]
      requestBody:
        required: true
        content: {application/json: {schema: {$ref: "#/components/schemas/TrainingRequest"}}}
      responses:
        "202":
          description: Queued
          content: {application/json: {schema: {$ref: "#/components/schemas/TrainingJob"}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "409":
          description: Every kept job (max_jobs_kept, 100) is still queued or running; finished jobs beyond the limit are forgotten, oldest first
          content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
  /training/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 0, maximum: 9007199254740991}, description: "A job id; anything but a non-negative integer is answered 422"}
    get:
      summary: One job's state, progress, reward summary and reward curve, times and error
      description: >-
        The job's status with its reward curve: every episode the job has finished, sampled evenly
        down to at most 500. Its state changes and each finished episode are also pushed as job and
        job_progress events on GET /events.
      responses:
        "200":
          description: The job
          content: {application/json: {schema: {$ref: "#/components/schemas/TrainingJobDetail"}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
    delete:
      summary: Cancel a job; it stops within an episode and saves a checkpoint
      security: [{bearer: []}]
      responses:
        "202":
          description: Cancellation requested
          content: {application/json: {schema: {$ref: "#/components/schemas/TrainingJob"}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
  /policies:
    get:
      summary: The active policy and those that can be activated
      responses:
        "200":
          description: Policies
          content: {application/json: {schema: {$ref: "#/components/schemas/PolicyList"}}}
  /policies/active:
    put:
      summary: Swap the active policy without dropping a request
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [name]
              properties:
                name: {type: string, description: "A name from GET /policies; `fixed` for the built-in rule"}
      responses:
        "200":
          description: The policy now active
          content: {application/json: {schema: {$ref: "#/components/schemas/PolicyInfo"}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
  /zones:
    get:
      summary: The bridge's zones
      responses:
        "200":
          description: Zones
          content:
            application/json:
              schema:
                type: object
                required: [zones]
                properties:
                  zones: {type: array, items: {$ref: "#/components/schemas/Zone"}}
        "503": {$ref: "#/components/responses/Unavailable"}
  /zones/{id}/history:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: limit, in: query, required: false, schema: {type: integer, minimum: 1, maximum: 1000, default: 48}}
      - {name: from, in: query, required: false, description: "Start of the window: slots starting at or after it, Unix seconds (a 64-bit integer)", schema: {type: integer, minimum: -9223372036854775808, maximum: 9223372036854775807}}
      - {name: to, in: query, required: false, description: "End of the window: slots starting at or before it, Unix seconds (a 64-bit integer)", schema: {type: integer, minimum: -9223372036854775808, maximum: 9223372036854775807}}
      - {name: max_points, in: query, required: false, description: "Most points of the window; a longer window is averaged into buckets of consecutive slots", schema: {type: integer, minimum: 2, maximum: 10000, default: 2000}}
    get:
      summary: A zone's newest state and set-point rows, and its slots over a window
      description: >-
        states and setpoints are the newest rows (at most limit of each), newest first. When the
        query names from, to or max_points, window holds the zone's slots in that window (open
        ends allowed), oldest first, each with its set-points, the HVAC electricity it used, the
        predicted comfort and the humidity limit: what the dashboard's charts draw.
      responses:
        "200":
          description: Rows, newest first, and the window when asked
          content:
            application/json:
              schema:
                type: object
                required: [zone_id, states, setpoints]
                properties:
                  zone_id: {type: string}
                  states: {type: array, items: {$ref: "#/components/schemas/ZoneState"}}
                  setpoints: {type: array, items: {$ref: "#/components/schemas/ZoneSetpoint"}}
                  window: {$ref: "#/components/schemas/HistoryWindow"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /fleet:
    get:
      summary: Every zone at a glance, for the dashboard's overview
      description: >-
        Each zone's newest state row, the set-points in force and who decided them, the predicted
        comfort, the energy of the current local day and the age of the newest row, flagged stale
        or on fallback. Two database statements for the whole fleet, whatever its size.
      responses:
        "200":
          description: The fleet
          content: {application/json: {schema: {$ref: "#/components/schemas/Fleet"}}}
        "503": {$ref: "#/components/responses/Unavailable"}
  /savings:
    get:
      summary: Energy and comfort of the run so far, measured, beside the active policy's expected saving
      description: >-
        Two parts kept apart. measured: from the database, every answered slot whose next state row
        has arrived, grouped by who decided it (that row carries the slot's HVAC electricity and the
        indoor state it led to, whose comfort is predicted with the service's model). The deciders
        ran at different hours with different weather and occupancy, so the entries are not a
        like-for-like comparison; the fixed rule's counterfactual in the policy's hours is not
        observed. expected: the active policy and the fixed rule simulated on the same test days of
        the problem it was trained on, recorded at the end of training (evaluation.json in its
        policy directory); null, with the reason, for the fixed rule or a policy without the record.
        Two statements read the run's answered slots (totals summed in the database; the occupied
        slots, whose comfort is predicted), so the cost grows with the run.
      responses:
        "200":
          description: The savings
          content: {application/json: {schema: {$ref: "#/components/schemas/Savings"}}}
        "503": {$ref: "#/components/responses/Unavailable"}
  /events:
    get:
      summary: Live events, as server-sent events
      description: >-
        A text/event-stream that opens with a hello event (data {"kind":"hello","policy":…,
        "subscribers":…}) and then relays, as they happen, slots events (the bridge loop answered
        a batch: {"kind":"slots","oldest_slot_idx":…,"newest_slot_idx":…,"rows":…,"fallbacks":…,
        "zones":[…]}, where each of zones is a zone's newest state row of the batch with its answer
        and comfort: zone_id, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, t_out_c, rh_out_pct,
        occupants, hvac_kwh, created_at_ms, t_set_c, rh_set_pct, decided_by, is_fallback,
        hvac_on, sensation, ppd, as in FleetZone, hvac_on telling whether the HVAC runs),
        policy events (the active policy changed: {"kind":"policy","label":…}), job events (a
        training job was queued, started, cancelled or ended: {"kind":"job","id":…,"state":…}) and
        job_progress events (a training job finished an episode: {"kind":"job_progress","id":…,
        "episode":…,"slots":…,"total_slots":…,"episode_return":…,"moving_avg_return":…}). Every data field
        is one JSON object. A subscriber that falls more than 256 events behind gets a resync event
        and should reload what it shows. A comment is sent every 15 s on an idle stream, and the
        stream ends when the service stops. Clients without SSE can poll /fleet instead. Events are
        published once into one broadcast shared by all subscribers: no subscriber reads the database.
      responses:
        "200":
          description: The event stream
          content: {text/event-stream: {schema: {type: string}}}
  /:
    get:
      summary: The operator dashboard (HTML), which uses only this API
      responses:
        "200":
          description: The page
          content: {text/html: {schema: {type: string}}}
  /assets/{file}:
    parameters:
      - {name: file, in: path, required: true, schema: {type: string}}
    get:
      summary: The dashboard's embedded scripts and styles (dashboard.js, dashboard.css, uPlot.iife.min.js, uPlot.min.css)
      responses:
        "200":
          description: The asset (text/javascript or text/css)
          content: {text/javascript: {schema: {type: string}}}
        "404": {$ref: "#/components/responses/NotFound"}
  /health:
    get:
      summary: Process and database health, within a second whatever the database does
      responses:
        "200":
          description: Healthy
          content: {application/json: {schema: {$ref: "#/components/schemas/Health"}}}
        "503":
          description: The database failed or did not answer in time (status degraded, down lists it)
          content: {application/json: {schema: {$ref: "#/components/schemas/Health"}}}
  /metrics:
    get:
      summary: Prometheus metrics (requests, latency, bridge lag, fallbacks, training progress)
      responses:
        "200":
          description: OpenMetrics text
          content: {application/openmetrics-text: {schema: {type: string}}}
