// The operator dashboard of `setpoint serve`: fleet overview, zone charts, savings, policies,
// training jobs and the comfort explorer, over the public API only. Live updates come from the service's
// server-sent events (GET /events); while they are unavailable the page polls. The bearer token is
// kept in this tab's sessionStorage and sent as an Authorization header, never in a URL.
"use strict";

(function () {
  const SLOT_S = 1800;
  const POLL_MS = 5000;
  const COLORS = {
    blue: "#0072b2", orange: "#e69f00", green: "#009e73", vermillion: "#d55e00",
    purple: "#cc79a7", sky: "#56b4e9", black: "#1b1b1b",
  };
  const $ = (id) => document.getElementById(id);
  const state = {
    view: "fleet", zone: null, window: "all", fleet: null, sort: { key: "zone_id", dir: 1 },
    token: sessionStorage.getItem("setpoint-token") || "", charts: {}, rewards: {}, selectedJob: null,
    live: false, pending: new Set(), busy: new Set(), comfortTimer: null,
  };
  // For tests and the curious: the charts and the last answers the page drew.
  window.setpointDashboard = { state, charts: state.charts, painted: false };

  const fmt = (v, digits) => (v === null || v === undefined || !Number.isFinite(v) ? "—" : v.toFixed(digits));
  const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  const age = (s) => (s === null || s === undefined ? "—" : s < 120 ? `${s.toFixed(0)} s` : s < 7200 ? `${(s / 60).toFixed(0)} min` : `${(s / 3600).toFixed(1)} h`);

  async function api(method, path, body) {
    const headers = { accept: "application/json" };
    if (body !== undefined) headers["content-type"] = "application/json";
    if (state.token) headers.authorization = `Bearer ${state.token}`;
    const response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    let data = null;
    try { data = await response.json(); } catch (_) { data = null; }
    if (!response.ok) {
      const why = data && (data.message || data.error) ? data.message || data.error : response.statusText;
      const err = new Error(`${response.status}: ${why}`);
      err.status = response.status;
      throw err;
    }
    return data;
  }

  function message(id, text, ok) {
    const el = $(id);
    el.textContent = text;
    el.className = `message ${ok ? "ok" : "error"}`;
  }

  // ---- routing -------------------------------------------------------------------------------
  function route() {
    const hash = location.hash || "#/";
    const zone = hash.match(/^#\/zone\/(.+)$/);
    const view = zone ? "zone" : ({ "#/savings": "savings", "#/policies": "policies", "#/training": "training", "#/comfort": "comfort" })[hash] || "fleet";
    state.view = view;
    state.zone = zone ? decodeURIComponent(zone[1]) : null;
    for (const section of document.querySelectorAll(".view")) section.hidden = section.id !== `view-${view}`;
    for (const link of document.querySelectorAll("nav a")) link.classList.toggle("active", link.dataset.view === view);
    refresh(view);
  }

  // Runs the loader of a view; a refresh asked while one is running runs once it ends.
  function refresh(view) {
    const loaders = { fleet: loadFleet, zone: loadZone, savings: loadSavings, policies: loadPolicies, training: loadTraining, comfort: loadComfort };
    if (state.busy.has(view)) { state.pending.add(view); return; }
    state.busy.add(view);
    Promise.resolve(loaders[view]()).catch((e) => showError(view, e)).finally(() => {
      state.busy.delete(view);
      if (state.pending.delete(view) && state.view === view) refresh(view);
    });
  }

  function showError(view, e) {
    const target = { savings: "savings-message", policies: "policy-message", training: "training-message", comfort: "comfort-message" }[view];
    if (target) message(target, e.message, false);
    else $(view === "zone" ? "zone-summary" : "fleet-count").textContent = `could not load: ${e.message}`;
  }

  // ---- fleet ---------------------------------------------------------------------------------
  async function loadFleet() {
    state.fleet = await api("GET", "/fleet");
    state.fleetLoadedAt = Date.now();
    renderFleet();
  }

  // Applies a slots event to the overview without asking the service: each zone's newest row
  // and answer, its comfort, and the day's energy (a state row carries the slot before's). A zone
  // the page does not know, or a new day, asks for the whole fleet again instead.
  function applyUpdates(updates) {
    const fleet = state.fleet;
    const byId = new Map(fleet.zones.map((z) => [z.zone_id, z]));
    let reload = false;
    for (const u of updates) {
      const z = byId.get(u.zone_id);
      if (!z || (z.slot_idx !== null && u.slot_idx <= z.slot_idx)) { reload = reload || !z; continue; }
      const intoDay = fleet.day_start_unix_s === null ? null : u.slot_start_unix_s - fleet.day_start_unix_s;
      if (intoDay === null || intoDay >= 86400) { reload = true; continue; }
      if (intoDay > 0) z.energy_today_kwh += u.hvac_kwh;
      Object.assign(z, {
        slot_idx: u.slot_idx, slot_start_unix_s: u.slot_start_unix_s, t_in_c: u.t_in_c, rh_in_pct: u.rh_in_pct,
        t_out_c: u.t_out_c, rh_out_pct: u.rh_out_pct, occupants: u.occupants, setpoint_slot_idx: u.slot_idx,
        t_set_c: u.t_set_c, rh_set_pct: u.rh_set_pct, decided_by: u.decided_by, hvac_on: u.hvac_on,
        sensation: u.sensation, ppd: u.ppd,
        fallback: u.is_fallback || u.decided_by === "simulator-hold", created_at_ms: u.created_at_ms,
      });
    }
    const newest = Math.max(...fleet.zones.map((z) => (z.slot_idx === null ? -Infinity : z.slot_idx)));
    fleet.newest_slot_idx = Number.isFinite(newest) ? newest : null;
    const now = Date.now();
    for (const z of fleet.zones) {
      if (z.created_at_ms !== undefined) z.state_age_s = Math.max(0, (now - z.created_at_ms) / 1000);
      z.stale = z.slot_idx === null || fleet.newest_slot_idx - z.slot_idx >= fleet.stale_after_slots;
    }
    if (reload) refresh("fleet");
    else renderFleet();
  }

  function flags(z) {
    const out = [];
    if (z.stale) out.push('<span class="flag stale" title="no recent state row">STALE</span>');
    if (z.fallback) out.push('<span class="flag fallback" title="fallback or simulator hold in force">FALLBACK</span>');
    if (z.hvac_on === false) out.push('<span class="flag off" title="the policy switched the HVAC off for this slot">HVAC OFF</span>');
    if (z.sensation !== null && z.sensation > 0.5) out.push('<span class="flag hot" title="predicted warm">WARM</span>');
    if (z.sensation !== null && z.sensation < -0.5) out.push('<span class="flag cold" title="predicted cool">COOL</span>');
    return out;
  }

  function renderFleet() {
    const fleet = state.fleet;
    if (!fleet) return;
    const zones = fleet.zones;
    const stale = zones.filter((z) => z.stale).length;
    const fallback = zones.filter((z) => z.fallback).length;
    const energy = zones.reduce((s, z) => s + z.energy_today_kwh, 0);
    const ppds = zones.map((z) => z.ppd).filter((p) => p !== null);
    const meanPpd = ppds.length ? ppds.reduce((a, b) => a + b, 0) / ppds.length : null;
    const tile = (k, v) => `<div class="tile"><div class="v">${v}</div><div class="k">${k}</div></div>`;
    $("fleet-tiles").innerHTML = [
      tile("zones", zones.length), tile("stale", stale), tile("on fallback", fallback),
      tile("energy today, kWh", fmt(energy, 1)), tile("mean PPD, %", fmt(meanPpd, 1)),
      tile("newest slot", fleet.newest_slot_idx === null ? "—" : fleet.newest_slot_idx),
      tile("comfort model", esc(fleet.comfort_model)),
    ].join("");
    const filter = $("fleet-filter").value.trim().toLowerCase();
    const onlyFlagged = $("fleet-flagged").checked;
    const { key, dir } = state.sort;
    const value = (z) => (key === "flags" ? flags(z).length : z[key]);
    const shown = zones
      .filter((z) => !onlyFlagged || z.stale || z.fallback)
      .filter((z) => !filter || `${z.zone_id} ${z.name} ${z.decided_by || ""}`.toLowerCase().includes(filter))
      .sort((a, b) => {
        const va = value(a), vb = value(b);
        if (va === vb) return a.zone_id < b.zone_id ? -1 : 1;
        if (va === null || va === undefined) return 1;
        if (vb === null || vb === undefined) return -1;
        return (va < vb ? -1 : 1) * dir;
      });
    const cell = (field, v, digits) => `<td class="num" data-field="${field}" data-value="${v === null ? "" : v}">${fmt(v, digits)}</td>`;
    $("fleet-body").innerHTML = shown.map((z) => {
      const f = flags(z);
      return `<tr data-zone="${esc(z.zone_id)}" class="${z.stale || z.fallback ? "flagged" : ""}" tabindex="0">` +
        `<td data-field="zone_id"><a href="#/zone/${encodeURIComponent(z.zone_id)}">${esc(z.zone_id)}</a> <span class="muted">${esc(z.name)}</span></td>` +
        cell("t_in_c", z.t_in_c, 2) + cell("rh_in_pct", z.rh_in_pct, 1) + cell("t_set_c", z.t_set_c, 2) +
        cell("rh_set_pct", z.rh_set_pct, 1) +
        `<td data-field="decided_by">${esc(z.decided_by || "—")}</td>` +
        cell("sensation", z.sensation, 2) + cell("ppd", z.ppd, 1) + cell("energy_today_kwh", z.energy_today_kwh, 2) +
        `<td class="num" data-field="state_age_s">${age(z.state_age_s)}</td><td data-field="flags">${f.join("") || '<span class="muted">ok</span>'}</td></tr>`;
    }).join("");
    $("fleet-count").textContent = `${shown.length} of ${zones.length} zones`;
    for (const th of document.querySelectorAll("#fleet-table th")) {
      th.classList.toggle("sorted-asc", th.dataset.key === key && dir === 1);
      th.classList.toggle("sorted-desc", th.dataset.key === key && dir === -1);
      th.setAttribute("aria-sort", th.dataset.key === key ? (dir === 1 ? "ascending" : "descending") : "none");
    }
    if (!window.setpointDashboard.painted) {
      window.setpointDashboard.painted = true;
      requestAnimationFrame(() => performance.mark("fleet-painted"));
    }
  }

  // ---- zone charts ---------------------------------------------------------------------------
  // Shades the occupied slots, and for the comfort chart the band |sensation| <= D. The holder
  // carries the points being drawn, so that a chart updated in place shades its new data.
  function shading(holder, band) {
    return {
      hooks: {
        drawClear: [(u) => {
          const ctx = u.ctx;
          const { top, height, left, width } = u.bbox;
          ctx.save();
          ctx.beginPath();
          ctx.rect(left, top, width, height);
          ctx.clip();
          if (band !== null) {
            const y0 = u.valToPos(band, "y", true), y1 = u.valToPos(-band, "y", true);
            ctx.fillStyle = "rgba(0, 158, 115, 0.13)";
            ctx.fillRect(left, Math.min(y0, y1), width, Math.abs(y1 - y0));
          }
          ctx.fillStyle = "rgba(230, 159, 0, 0.13)";
          for (const p of holder.points) {
            if (!p.occupied) continue;
            const x0 = u.valToPos(p.slot_start_unix_s, "x", true);
            const x1 = u.valToPos(p.slot_start_unix_s + holder.bucketS, "x", true);
            ctx.fillRect(x0, top, Math.max(1, x1 - x0), height);
          }
          ctx.restore();
        }],
      },
    };
  }

  // The building's clock: uPlot labels a Date's local fields, so shift by the browser's offset.
  const buildingDate = (offsetH) => (ts) => {
    const shifted = (ts + offsetH * 3600) * 1000;
    return new Date(shifted + new Date(shifted).getTimezoneOffset() * 60000);
  };

  function chart(id, seriesSpec, data, yLabel, points, bucketS, band, offsetH) {
    const el = $(id);
    const existing = state.charts[id];
    if (existing && existing.series.length === seriesSpec.length + 1) {
      existing.shadingHolder.points = points;
      existing.shadingHolder.bucketS = bucketS;
      existing.setData(data);
      return existing;
    }
    if (existing) existing.destroy();
    const holder = { points, bucketS };
    const u = new uPlot({
      width: Math.max(280, el.clientWidth || 600), height: 240, plugins: [shading(holder, band)],
      tzDate: buildingDate(offsetH),
      scales: { x: { time: true } },
      axes: [
        { label: `building time (UTC${offsetH >= 0 ? "+" : ""}${offsetH} h)`, stroke: COLORS.black, space: 90 },
        { label: yLabel, stroke: COLORS.black, size: 70 },
      ],
      series: [{ label: "time" }].concat(seriesSpec),
      legend: { live: true },
    }, data, el);
    u.shadingHolder = holder;
    state.charts[id] = u;
    return u;
  }

  async function loadZone() {
    const zone = state.zone;
    $("zone-title").textContent = `Zone ${zone}`;
    for (const b of document.querySelectorAll("button.win")) b.classList.toggle("active", b.dataset.window === state.window);
    const base = `/zones/${encodeURIComponent(zone)}/history?limit=1&max_points=2000`;
    let query = base;
    if (state.window !== "all") {
      const newest = await api("GET", `/zones/${encodeURIComponent(zone)}/history?limit=1`);
      const last = newest.states.length ? newest.states[0].slot_start_unix_s : 0;
      const span = state.window === "24h" ? 86400 : 7 * 86400;
      query = `${base}&from=${last - span + SLOT_S}&to=${last}`;
    }
    const history = await api("GET", query);
    const w = history.window;
    const p = w.points;
    const bucketS = w.bucket_slots * SLOT_S;
    const xs = p.map((q) => q.slot_start_unix_s);
    const col = (k) => p.map((q) => (q[k] === null || q[k] === undefined ? null : q[k]));
    const line = (label, stroke, extra) => Object.assign({ label, stroke, width: 2, spanGaps: false }, extra || {});
    const step = { paths: uPlot.paths.stepped({ align: 1 }) };
    chart("chart-temperature", [
      line("indoor, °C", COLORS.blue),
      line("outdoor, °C", COLORS.green),
      line("set-point, °C", COLORS.vermillion, Object.assign({ dash: [6, 4] }, step)),
    ], [xs, col("t_in_c"), col("t_out_c"), col("t_set_c")], "°C", p, bucketS, null, w.utc_offset_h);
    chart("chart-humidity", [
      line("indoor RH, %", COLORS.blue),
      line("RH set-point, %", COLORS.vermillion, Object.assign({ dash: [6, 4] }, step)),
      line("humidity limit, %", COLORS.purple, { dash: [2, 3] }),
    ], [xs, col("rh_in_pct"), col("rh_set_pct"), col("rh_limit_pct")], "%", p, bucketS, null, w.utc_offset_h);
    chart("chart-energy", [
      line("HVAC electricity, kWh per slot", COLORS.orange, { fill: "rgba(230,159,0,0.25)", paths: uPlot.paths.bars({ size: [0.9, 40] }) }),
    ], [xs, col("hvac_kwh")], "kWh per slot", p, bucketS, null, w.utc_offset_h);
    chart("chart-comfort", [
      line(`sensation (${w.comfort_model})`, COLORS.blue),
      line("PPD / 100", COLORS.purple, { dash: [4, 3], value: (u, v) => (v === null ? "—" : `${(v * 100).toFixed(1)} %`) }),
    ], [xs, col("sensation"), p.map((q) => (q.ppd === null ? null : q.ppd / 100))], "sensation, −3..+3", p, bucketS, w.comfort_threshold, w.utc_offset_h);
    const bucket = w.bucket_slots > 1 ? `, averaged in buckets of ${w.bucket_slots} slots` : "";
    $("zone-summary").textContent = `${w.window_slots} slots, ${p.length} points${bucket}; band: |sensation| ≤ ${w.comfort_threshold}`;
    $("zone-summary").dataset.points = String(p.length);
  }

  // ---- savings -------------------------------------------------------------------------------
  async function loadSavings() {
    const s = await api("GET", "/savings");
    const pct = (v) => (v === null ? null : 100 * v);
    const cell = (field, v, digits) => `<td class="num" data-field="${field}" data-value="${v === null ? "" : v}">${fmt(v, digits)}</td>`;
    $("savings-measured-body").innerHTML = s.measured.map((m) => {
      const who = `${esc(m.decided_by)}${m.active ? ' <span class="muted">(active)</span>' : ""}${m.fixed_rule ? ' <span class="muted">(fixed rule)</span>' : ""}`;
      return `<tr data-decider="${esc(m.decided_by)}" class="${m.active ? "active-policy" : ""}"><td>${who}</td>` +
        cell("zones", m.zones, 0) + cell("zone_slots", m.zone_slots, 0) + cell("hvac_kwh", m.hvac_kwh, 2) +
        cell("kwh_per_zone_day", m.kwh_per_zone_day, 2) + cell("occupied_slots", m.occupied_slots, 0) +
        cell("mean_abs_sensation", m.mean_abs_sensation, 3) + cell("occupied_discomfort_share", pct(m.occupied_discomfort_share), 1) +
        cell("mean_ppd", m.mean_ppd, 1) + "</tr>";
    }).join("") || '<tr><td colspan="9" class="muted">no answered slot with its next state row yet</td></tr>';
    const e = s.expected;
    if (!e) {
      $("savings-expected").innerHTML = `<p class="muted" id="savings-expected-none">${esc(s.expected_unavailable || "none")}</p>`;
    } else {
      const row = (label, f) => `<tr data-controller="${label}"><td>${label}</td>` +
        cell("kwh_per_day", f.kwh_per_day, 2) + cell("mean_abs_comfort", f.mean_abs_comfort, 3) +
        cell("occupied_violation_share", 100 * f.occupied_violation_share, 1) + cell("mean_ppd", f.mean_ppd, 1) +
        cell("mean_reward", f.mean_reward, 2) + "</tr>";
      $("savings-expected").innerHTML =
        `<p><span class="big" id="savings-expected-pct" data-value="${e.energy_saving_pct}">${fmt(e.energy_saving_pct, 1)} %</span> ` +
        `electricity saved by <strong>${esc(e.policy)}</strong> against the fixed rule (${fmt(e.fixed_t_set_c, 1)} °C, ` +
        `${fmt(e.fixed_rh_set_pct, 0)} %) on the same ${e.test_days} simulated test days of its training problem` +
        `${e.comfort_model ? ` (comfort model ${esc(e.comfort_model)}, threshold D = ${e.threshold})` : ""}, ` +
        `with ${fmt(100 * e.policy_figures.occupied_violation_share, 1)} % of occupied slots uncomfortable against the rule's ` +
        `${fmt(100 * e.fixed_figures.occupied_violation_share, 1)} %` +
        `${e.policy_figures.occupied_violation_share > e.fixed_figures.occupied_violation_share ? ": the saving is bought with comfort" : ""}.</p>` +
        '<table class="grid" id="savings-expected-table"><thead><tr><th>Controller</th><th class="num">kWh per day</th>' +
        '<th class="num">Mean |sensation|</th><th class="num">Uncomfortable, % of occupied</th><th class="num">Mean PPD, %</th>' +
        '<th class="num">Mean return per day</th></tr></thead><tbody>' +
        row("policy", e.policy_figures) + row("fixed rule", e.fixed_figures) + "</tbody></table>";
    }
    $("savings-message").textContent = `comfort measured with ${s.comfort_model}; uncomfortable: |sensation| > ${s.comfort_threshold}`;
    $("savings-message").className = "message muted";
    window.setpointDashboard.lastSavings = s;
  }

  // ---- policies ------------------------------------------------------------------------------
  async function loadPolicies() {
    const list = await api("GET", "/policies");
    const a = list.active;
    $("policy-active").innerHTML = `<strong>Active:</strong> <span id="policy-active-name">${esc(a.name)}</span> ` +
      `<span class="muted">version ${esc(a.version)} · kind ${esc(a.kind)}` +
      `${a.features.length ? ` · features ${esc(a.features.join(", "))}` : ""}</span>`;
    $("policy-active").dataset.label = `${a.name}@${a.version}`;
    const num = (v, digits) => (v === undefined ? "—" : fmt(v, digits));
    const context = (p) => (p.seed === undefined ? "built-in rule" :
      `${esc(p.comfort || "—")}${p.features && p.features.length ? ` · ${esc(p.features.join(", "))}` : ""}`);
    const provenance = (p) => (p.seed === undefined ? "built-in rule" :
      `${esc(p.kind)} · ${num(p.training_hours, 0)} h (${p.episodes === undefined ? "—" : p.episodes} episodes) · seed ${p.seed} · ` +
      `selection score ${num(p.selection_score, 3)}${p.selection_episode === undefined ? "" : ` at episode ${p.selection_episode}`} · ` +
      `expected saving ${num(p.expected_energy_saving_pct, 1)} %`);
    const active = list.available.find((p) => p.name === a.name);
    if (active) $("policy-active").innerHTML += `<div class="muted" id="policy-active-provenance">trained: ${provenance(active)}</div>`;
    $("policy-list").innerHTML = list.available.map((p) =>
      `<tr data-policy="${esc(p.name)}"><td>${esc(p.name)}${p.path ? ` <span class="muted">${esc(p.path)}</span>` : ""}</td>` +
      `<td data-field="kind">${esc(p.kind)}</td>` +
      `<td class="num" data-field="training_hours" data-value="${p.training_hours === undefined ? "" : p.training_hours}">${num(p.training_hours, 0)}</td>` +
      `<td class="num" data-field="seed">${p.seed === undefined ? "—" : p.seed}</td>` +
      `<td class="num" data-field="selection_score" data-value="${p.selection_score === undefined ? "" : p.selection_score}">${num(p.selection_score, 3)}</td>` +
      `<td class="num" data-field="expected_energy_saving_pct">${num(p.expected_energy_saving_pct, 1)}</td>` +
      `<td class="muted">${context(p)}</td>` +
      `<td>${p.name === a.name ? '<span class="muted">active</span>' : `<button type="button" data-activate="${esc(p.name)}">Activate</button>`}</td></tr>`).join("");
  }

  async function activate(name) {
    if (!state.token) { message("policy-message", "Refused: enter the operator token first", false); return; }
    try {
      const info = await api("PUT", "/policies/active", { name });
      message("policy-message", `Active policy is now ${info.name}@${info.version}`, true);
    } catch (e) {
      message("policy-message", `Refused: ${e.message}`, false);
    }
    await loadPolicies();
  }

  // ---- training ------------------------------------------------------------------------------
  // A job's curve: the points GET /training/{id} gave (at most 500, sampled evenly) and the
  // episodes pushed since as job_progress events.
  function curveOf(id) {
    return state.rewards[id] || (state.rewards[id] = { points: new Map(), episodes: 0, loaded: false });
  }

  function drawReward(id) {
    const curve = state.rewards[id];
    if (!curve) return;
    const entries = [...curve.points.entries()].sort((x, y) => x[0] - y[0]);
    const shown = entries.length < curve.episodes ? `${entries.length} of ${curve.episodes} episodes, sampled evenly` : `${entries.length} episodes`;
    $("reward-caption").textContent = `Reward curve of job ${id} (${shown})`;
    $("reward-caption").dataset.points = String(entries.length);
    $("reward-caption").dataset.job = String(id);
    const data = [entries.map((e) => e[0]), entries.map((e) => e[1][0]), entries.map((e) => e[1][1])];
    const el = $("chart-reward");
    if (!state.charts["chart-reward"]) {
      state.charts["chart-reward"] = new uPlot({
        width: Math.max(280, el.clientWidth || 600), height: 220, scales: { x: { time: false } },
        axes: [{ label: "episode", incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000] },
          { label: "return per episode", size: 70 }],
        series: [{ label: "episode" }, { label: "episode return", stroke: COLORS.blue, width: 2 },
          { label: "moving average (20)", stroke: COLORS.orange, width: 2, dash: [5, 3] }],
      }, data, el);
    } else state.charts["chart-reward"].setData(data);
  }

  // A job_progress event: one more episode, drawn without asking the service.
  function applyProgress(p) {
    window.setpointDashboard.progressEvents = (window.setpointDashboard.progressEvents || 0) + 1;
    const curve = curveOf(p.id);
    curve.points.set(p.episode, [p.episode_return, p.moving_avg_return]);
    curve.episodes = Math.max(curve.episodes, p.episode);
    if (state.view !== "training") return;
    const row = document.querySelector(`#training-list tr[data-job="${p.id}"]`);
    if (row) {
      row.querySelector('[data-field="progress"]').textContent = `${((100 * p.slots) / p.total_slots).toFixed(0)} %`;
      row.querySelector('[data-field="last_return"]').textContent = fmt(p.episode_return, 2);
      row.querySelector('[data-field="moving_avg_return"]').textContent = fmt(p.moving_avg_return, 2);
    }
    if ((state.selectedJob || state.newestJob) === p.id) drawReward(p.id);
  }

  async function loadTraining() {
    const list = await api("GET", "/training");
    $("training-list").innerHTML = list.jobs.slice().reverse().map((j) => {
      const progress = j.total_slots ? `${((100 * j.slots) / j.total_slots).toFixed(0)} %` : "—";
      const live = j.state === "queued" || j.state === "running";
      return `<tr data-job="${j.id}"><td>${j.id}</td><td>${esc(j.request.agent)} · ${j.request.hours} h · seed ${j.request.seed}</td>` +
        `<td data-field="state">${esc(j.state)}${j.error ? ` <span class="muted">${esc(j.error)}</span>` : ""}</td><td class="num" data-field="progress">${progress}</td>` +
        `<td class="num" data-field="last_return">${fmt(j.last_return, 2)}</td><td class="num" data-field="moving_avg_return">${fmt(j.moving_avg_return, 2)}</td>` +
        `<td>${live ? `<button type="button" data-cancel="${j.id}">Cancel</button>` : ""}</td></tr>`;
    }).join("");
    state.newestJob = list.jobs.length ? list.jobs[list.jobs.length - 1].id : null;
    const selected = state.selectedJob || state.newestJob;
    if (selected !== null) {
      // The whole curve as the service keeps it; events pushed since add to it.
      const detail = await api("GET", `/training/${selected}`);
      const curve = curveOf(selected);
      curve.points = new Map(detail.reward_curve.points.map((q) => [q.episode, [q.episode_return, q.moving_avg_return]]));
      curve.episodes = detail.reward_curve.episodes;
      curve.loaded = true;
      drawReward(selected);
    }
    // Polling is the fallback while the events are down.
    if (!state.live && list.jobs.some((j) => j.state === "queued" || j.state === "running")) {
      clearTimeout(state.trainingTimer);
      state.trainingTimer = setTimeout(() => state.view === "training" && refresh("training"), 2000);
    }
  }

  async function startTraining(event) {
    event.preventDefault();
    if (!state.token) { message("training-message", "Refused: enter the operator token first", false); return; }
    const body = {
      agent: $("train-agent").value, hours: Number($("train-hours").value),
      seed: Number($("train-seed").value), comfort: $("train-comfort").value,
    };
    try {
      const job = await api("POST", "/training", body);
      state.selectedJob = job.id;
      message("training-message", `Job ${job.id} queued`, true);
    } catch (e) { message("training-message", `Refused: ${e.message}`, false); }
    refresh("training");
  }

  async function cancelJob(id) {
    try { await api("DELETE", `/training/${id}`); message("training-message", `Job ${id}: cancel asked`, true); }
    catch (e) { message("training-message", `Refused: ${e.message}`, false); }
    refresh("training");
  }

  // ---- comfort explorer ----------------------------------------------------------------------
  const SLIDERS = [
    ["ta", "Air temperature", 10, 40, 0.1, 24, "°C"], ["tr", "Mean radiant temperature", 10, 40, 0.1, 24, "°C"],
    ["rh", "Relative humidity", 0, 100, 1, 55, "%"], ["vel", "Air speed", 0, 1.5, 0.05, 0.1, "m/s"],
    ["met", "Metabolic rate", 0.8, 4, 0.1, 1.1, "met"], ["clo", "Clothing", 0, 2, 0.05, 0.5, "clo"],
    ["t_out", "Outdoor temperature", -10, 45, 0.5, 30, "°C"], ["rh_out", "Outdoor humidity", 0, 100, 1, 75, "%"],
  ];

  function buildSliders() {
    $("comfort-form").innerHTML = SLIDERS.map(([k, label, min, max, step, value, unit]) =>
      `<label><span class="name">${label}, ${unit}</span><input type="range" id="in-${k}" name="${k}" min="${min}" max="${max}" step="${step}" value="${value}">` +
      `<output id="val-${k}" for="in-${k}">${value}</output></label>`).join("") +
      '<p class="muted">Outside the ISO 7730 ranges PMV is computed anyway (allow_out_of_range).</p>';
    $("comfort-form").addEventListener("input", () => {
      for (const [k] of SLIDERS) $(`val-${k}`).textContent = $(`in-${k}`).value;
      clearTimeout(state.comfortTimer);
      state.comfortTimer = setTimeout(() => refresh("comfort"), 120);
    });
  }

  async function loadComfort() {
    const body = { allow_out_of_range: true };
    for (const [k] of SLIDERS) body[k] = Number($(`in-${k}`).value);
    const r = await api("POST", "/comfort/predict", body);
    const put = (id, v, text) => { $(id).textContent = text; $(id).dataset.value = v === null ? "" : String(v); };
    put("out-sensation", r.sensation, r.sensation === null ? "no network loaded" : fmt(r.sensation, 3));
    put("out-pmv", r.pmv, fmt(r.pmv, 3));
    put("out-ppd", r.ppd, fmt(r.ppd, 2));
    put("out-support", r.in_support, r.in_support === null ? "unknown" : r.in_support ? "yes" : "no — outside the data it was trained on");
    $("comfort-message").textContent = "";
    window.setpointDashboard.lastComfort = { request: body, response: r };
  }

  // ---- live updates --------------------------------------------------------------------------
  function setLive(text, cls) { const el = $("live"); el.textContent = text; el.className = `live ${cls}`; }

  let pollTimer = null;
  function startPolling() {
    if (pollTimer) return;
    setLive("polling", "poll");
    pollTimer = setInterval(() => { if (["fleet", "zone", "savings"].includes(state.view)) refresh(state.view); }, POLL_MS);
  }
  function stopPolling() { clearInterval(pollTimer); pollTimer = null; }

  function connect() {
    if (!window.EventSource) { startPolling(); return; }
    const source = new EventSource("/events");
    source.addEventListener("open", () => { state.live = true; stopPolling(); setLive("live", "on"); });
    source.addEventListener("error", () => { state.live = false; startPolling(); });
    source.addEventListener("slots", (e) => {
      let event = null;
      try { event = JSON.parse(e.data); } catch (_) { event = null; }
      if (state.view === "fleet") {
        // The events carry each slot's rows; a full reload every ten minutes catches what they
        // cannot (a slot that a lagging batch skipped).
        const fresh = state.fleetLoadedAt && Date.now() - state.fleetLoadedAt < 600000;
        if (event && state.fleet && fresh && !state.busy.has("fleet")) applyUpdates(event.zones);
        else refresh("fleet");
      } else if (state.view === "zone" && (!event || event.zones.some((z) => z.zone_id === state.zone))) {
        refresh("zone");
      } else if (state.view === "savings" && Date.now() - (state.savingsAt || 0) > 5000) {
        // The savings read the whole run: at most once every five seconds.
        state.savingsAt = Date.now();
        refresh("savings");
      }
    });
    source.addEventListener("resync", () => { if (["fleet", "zone", "savings", "training"].includes(state.view)) refresh(state.view); });
    source.addEventListener("policy", () => { if (state.view === "policies" || state.view === "savings") refresh(state.view); });
    source.addEventListener("job", () => { if (state.view === "training") refresh("training"); });
    source.addEventListener("job_progress", (e) => {
      let p = null;
      try { p = JSON.parse(e.data); } catch (_) { p = null; }
      if (p) applyProgress(p);
    });
  }

  // ---- wiring --------------------------------------------------------------------------------
  function init() {
    $("token").value = state.token;
    $("token-state").textContent = state.token ? "token set" : "";
    $("token-form").addEventListener("submit", (e) => {
      e.preventDefault();
      state.token = $("token").value.trim();
      if (state.token) sessionStorage.setItem("setpoint-token", state.token);
      else sessionStorage.removeItem("setpoint-token");
      $("token-state").textContent = state.token ? "token set" : "no token";
    });
    $("fleet-filter").addEventListener("input", renderFleet);
    $("fleet-flagged").addEventListener("change", renderFleet);
    document.querySelector("#fleet-table thead").addEventListener("click", (e) => {
      const th = e.target.closest("th");
      if (!th) return;
      state.sort = { key: th.dataset.key, dir: state.sort.key === th.dataset.key ? -state.sort.dir : 1 };
      renderFleet();
    });
    $("fleet-body").addEventListener("keydown", (e) => {
      const tr = e.target.closest("tr");
      if (tr && e.key === "Enter") location.hash = `#/zone/${encodeURIComponent(tr.dataset.zone)}`;
    });
    $("fleet-body").addEventListener("click", (e) => {
      const tr = e.target.closest("tr");
      if (tr && !e.target.closest("a")) location.hash = `#/zone/${encodeURIComponent(tr.dataset.zone)}`;
    });
    for (const b of document.querySelectorAll("button.win")) {
      b.addEventListener("click", () => { state.window = b.dataset.window; refresh("zone"); });
    }
    $("policy-list").addEventListener("click", (e) => {
      const b = e.target.closest("button[data-activate]");
      if (b) activate(b.dataset.activate);
    });
    $("training-form").addEventListener("submit", startTraining);
    $("training-list").addEventListener("click", (e) => {
      const b = e.target.closest("button[data-cancel]");
      if (b) { cancelJob(Number(b.dataset.cancel)); return; }
      const tr = e.target.closest("tr[data-job]");
      if (tr) { state.selectedJob = Number(tr.dataset.job); refresh("training"); }
    });
    buildSliders();
    window.addEventListener("hashchange", route);
    window.addEventListener("resize", () => {
      for (const [id, u] of Object.entries(state.charts)) {
        const el = $(id);
        if (el && el.clientWidth) u.setSize({ width: el.clientWidth, height: u.height });
      }
    });
    connect();
    route();
  }

  init();
})();
