// orthorobots studio: the page. Vanilla JavaScript, no external code but meshcat's bundled viewer (main.min.js).
// The state lives in the URL's query; every change asks the server for the section (coalesced: while a request is
// in flight only the latest change waits), draws it in the SVG from the geometry JSON, then asks for the 3D scene.
(function () {
  "use strict";

  const LENGTHS = ["d2", "d3", "r2", "r3", "d4"];
  const SVG = "http://www.w3.org/2000/svg";
  const TOPOLOGY_DELAY = 600;  // ms without a change before the topology is asked for
  // The URL is written at most once in URL_EVERY ms while the design changes (the last change always): each
  // history.replaceState costs the browser about 10 ms of processor time, which a drag would take from the analysis.
  const URL_EVERY = 400;
  const client = Math.random().toString(36).slice(2);
  // What tests and the benchmark read: the state, the last answers, the latencies (ms) measured with performance
  // marks from an input event to the repainted section and readout ("section") and to the drawn 3D view ("scene").
  const S = window.studio = {
    state: null, config: null, result: null, error: null, point: null, topology: null, proof: null,
    seq: 0, inputs: {}, latencies: {section: [], scene: []}, drawn: {section: 0, scene: 0}, waiters: [],
    robotKey: null,
    busy: {section: false, scene: false}, poseIndex: 0, sent: {}, timings: [], sceneSteps: [], sectionSteps: [],
  };
  const $ = (id) => document.getElementById(id);
  let viewer = null;
  let cameraSet = false;

  // ---------------------------------------------------------------------------------------------- state and URL
  function readUrl() {
    const q = new URLSearchParams(location.search);
    const state = {};
    for (const [k, v] of q.entries()) { state[k] = v; }
    return state;
  }

  function query(state) {
    const parts = ["family=" + encodeURIComponent(state.family)];
    for (const p of S.config.families[state.family]) { parts.push(p + "=" + encodeURIComponent(state[p])); }
    for (const k of ["kmin", "method", "posture", "resolution"]) { parts.push(k + "=" + encodeURIComponent(state[k])); }
    if (state.preset) { parts.push("preset=" + encodeURIComponent(state.preset)); }
    return parts.join("&");
  }

  function writeUrl() {
    const search = "?" + query(S.state) + (S.state.heat ? "&field=kinv" : "");
    if (search !== location.search) { history.replaceState(null, "", search); }
  }

  let urlTimer = null, urlWritten = -Infinity;
  function scheduleUrl() {
    if (urlTimer !== null) { return; }  // the pending write will write the latest state
    urlTimer = setTimeout(() => {
      urlTimer = null;
      urlWritten = performance.now();
      writeUrl();
    }, Math.max(0, urlWritten + URL_EVERY - performance.now()));
  }

  // ------------------------------------------------------------------------------------------------- requests
  // A lane: one request in flight; a newer call replaces the one waiting (the latest wins, no queue builds up).
  function lane(name, send) {
    let waiting = null;
    function run(job) {
      S.busy[name] = true;
      S.sent[name] = (S.sent[name] || 0) + 1;
      send(job).catch((e) => console.warn(name, e)).finally(() => {
        S.busy[name] = false;
        if (waiting) { const next = waiting; waiting = null; run(next); }
      });
    }
    return function (job) { if (S.busy[name]) { waiting = job; } else { run(job); } };
  }

  async function getJson(url, options) {
    const response = await fetch(url, options);
    return response.json();
  }

  function keep(list, item) {  // the last 1000 of a record
    list.push(item);
    if (list.length > 1000) { list.shift(); }
  }

  function afterPaint(callback) {
    requestAnimationFrame(() => setTimeout(callback, 0));
  }

  function settle(kind, seq) {
    const now = performance.now();
    for (const key of Object.keys(S.inputs)) {
      const k = Number(key);
      if (k <= seq && k > S.drawn[kind]) {
        const t0 = S.inputs[key];
        keep(S.latencies[kind], now - t0);
        try { performance.measure(kind + "-" + k, {start: t0, end: now}); } catch (e) { /* old browsers */ }
      }
    }
    S.drawn[kind] = Math.max(S.drawn[kind], seq);
    for (const key of Object.keys(S.inputs)) {
      if (Number(key) <= Math.min(S.drawn.section, S.drawn.scene)) { delete S.inputs[key]; }
    }
    S.waiters = S.waiters.filter((w) => {
      const done = S.drawn.section >= w.seq && (!w.scene || S.drawn.scene >= w.seq);
      if (done) { w.resolve(w.seq); }
      return !done;
    });
  }

  // A promise of the moment change ``seq`` is drawn: its section and readout (and its 3D view with ``scene``).
  // What the tests and the benchmark wait for (no polling that would compete with the page for the processor).
  S.whenDrawn = (seq, scene) => new Promise((resolve) => {
    S.waiters.push({seq: seq, scene: scene, resolve: resolve});
    settle("section", 0);
  });

  // The browser's own timestamps of a request (Resource Timing): when it was sent and when its answer began and
  // ended arriving, beside the page's marks.
  function networkSteps(t, url) {
    const entries = performance.getEntriesByName(url);
    const e = entries[entries.length - 1];
    if (e) { t.requested = e.requestStart || e.fetchStart; t.first_byte = e.responseStart; t.last_byte = e.responseEnd; }
    performance.clearResourceTimings();
  }

  function serverTiming(response) {  // "name;dur=ms, ..." -> {name: ms}: the server's steps, wall and CPU time
    const out = {};
    for (const part of (response.headers.get("Server-Timing") || "").split(",")) {
      const m = /^\s*([\w-]+);dur=([\d.]+)/.exec(part);
      if (m) { out[m[1]] = Number(m[2]); }
    }
    return out;
  }

  const sectionLane = lane("section", async (job) => {
    const url = "api/section?" + job.query + (job.heat ? "&field=kinv" : "") + "&client=" + client;
    const response = await fetch(url);
    const text = await response.text();
    const out = JSON.parse(text);
    if (out.superseded) { return; }
    if (!out.ok) {
      showError(out.error);
      afterPaint(() => { settle("section", job.seq); settle("scene", job.seq); });
      return;
    }
    S.error = null;
    S.result = out;
    keep(S.timings, serverTiming(response));
    $("error").hidden = true;
    const t = {input: S.inputs[job.seq], answered: performance.now(), bytes: text.length};
    networkSteps(t, response.url);
    drawSection(out.geometry, job.heat);
    showReadout(out.readout, out.cli);
    t.drawn = performance.now();
    requestAnimationFrame(() => { t.frame = performance.now(); });
    afterPaint(() => { t.painted = performance.now(); settle("section", job.seq); });
    keep(S.sectionSteps, t);
    // The topology (about half a second of the server's time) waits until the design stops changing.
    clearTimeout(S.topologyTimer);
    S.topologyTimer = setTimeout(() => topologyLane({query: job.query}), TOPOLOGY_DELAY);
  });

  // The 3D view of a change is applied once the section of that change is painted (or after SECTION_FIRST ms):
  // the section comes first, and the server builds the scene while the page paints the section.
  const SECTION_FIRST = 1000;
  function sectionPainted(seq) {
    return Promise.race([S.whenDrawn(seq, false), new Promise((r) => setTimeout(r, SECTION_FIRST))]);
  }

  const sceneLane = lane("scene", async (job) => {
    const camera = cameraSet ? "" : "&camera=1";
    const robot = S.robotKey ? "&robot=" + S.robotKey : "";  // the server then sends the robot's transforms only
    const t = {input: S.inputs[job.seq], sent: performance.now()};
    const response = await fetch("api/scene?" + job.query + camera + robot + "&client=" + client);
    t.answered = performance.now();
    if (!response.ok || response.headers.get("Content-Type").indexOf("octet-stream") < 0) {
      settle("scene", job.seq);  // refused (the section shows why) or superseded
      return;
    }
    const buffer = await response.arrayBuffer();
    t.server = serverTiming(response);
    t.bytes = buffer.byteLength;
    t.ready = performance.now();
    await sectionPainted(job.seq);
    if (job.query !== query(S.state)) { settle("scene", job.seq); return; }  // a newer design is on its way
    t.received = performance.now();
    applyFrames(buffer);  // it replaces the design's objects and moves the robot (the server's delete commands)
    S.robotKey = response.headers.get("X-Robot");
    cameraSet = true;
    t.applied = performance.now();
    viewer.render();
    t.rendered = performance.now();
    keep(S.sceneSteps, t);
    afterPaint(() => { t.painted = performance.now(); settle("scene", job.seq); });
  });

  const topologyLane = lane("topology", async (job) => {
    const out = await getJson("api/topology?" + job.query + "&client=" + client);
    if (out.superseded || job.query !== query(S.state)) { return; }
    S.topology = out.ok === false ? null : out;
    showTopology();
  });

  const pointLane = lane("point", async (job) => {
    const out = await getJson("api/point?" + job.query + "&rho=" + job.rho + "&z=" + job.z + "&client=" + client);
    if (out.superseded || out.ok === false) { return; }
    S.point = out;
    showPoint(out, job.click);
    if (job.click) { pose(out); }
  });

  function applyFrames(buffer) {
    const view = new DataView(buffer);
    let at = 0;
    while (at + 4 <= buffer.byteLength) {
      const n = view.getUint32(at);
      viewer.handle_command_bytearray(new Uint8Array(buffer, at + 4, n));
      at += 4 + n;
    }
  }

  function changed() {
    S.seq += 1;
    S.inputs[S.seq] = performance.now();
    performance.mark("input-" + S.seq);
    sectionLane({query: query(S.state), heat: S.state.heat, seq: S.seq});
    sceneLane({query: query(S.state), seq: S.seq});  // in parallel: the server analyses the design once
    scheduleUrl();  // after the requests are sent
  }

  // ------------------------------------------------------------------------------------------------ controls
  function option(select, value, text) {
    const o = document.createElement("option");
    o.value = value;
    o.textContent = text === undefined ? value : text;
    select.appendChild(o);
  }

  function slider(name, min, max, step, onInput) {
    const row = document.createElement("div");
    row.className = "slider";
    row.id = "row-" + name;
    row.innerHTML = '<label for="' + name + '">' + name + '</label><input type="range" id="' + name +
      '-range" min="' + min + '" max="' + max + '" step="' + step + '"><input type="number" id="' + name +
      '" step="any" min="0">';
    $("lengths").appendChild(row);
    bind(name, onInput);
  }

  function bind(name, onInput) {
    const range = $(name + "-range");
    const number = $(name);
    range.addEventListener("input", () => { number.value = range.value; onInput(Number(range.value)); });
    number.addEventListener("change", () => { range.value = number.value; onInput(Number(number.value)); });
  }

  function setLength(name, value) {
    S.state[name] = value;
    S.state.preset = "";
    $("preset").value = "";
    changed();
  }

  function syncControls() {
    const free = S.config.families[S.state.family];
    $("family").value = S.state.family;
    $("preset").value = S.state.preset || "";
    for (const p of LENGTHS) {
      const locked = free.indexOf(p) < 0;
      $("row-" + p).classList.toggle("locked", locked);
      $(p).disabled = locked;
      $(p + "-range").disabled = locked;
      $(p).value = S.state[p];
      $(p + "-range").value = S.state[p];
    }
    for (const k of ["kmin", "posture", "method", "resolution"]) { $(k).value = S.state[k]; }
    $("kmin-range").value = S.state.kmin;
    $("heat").checked = !!S.state.heat;
  }

  function setupControls() {
    const c = S.config;
    option($("preset"), "", "(none)");
    for (const name of Object.keys(c.presets)) { option($("preset"), name); }
    for (const f of Object.keys(c.families)) {
      option($("family"), f, f === "general" ? "general (all five lengths)" : "type " + f + " (" +
        c.families[f].join(", ") + ")");
    }
    for (const r of c.resolutions) { option($("resolution"), r); }
    for (const p of LENGTHS) { slider(p, p === "d4" ? 0.01 : 0, 8, 0.01, (v) => setLength(p, v)); }
    bind("kmin", (v) => { S.state.kmin = v; changed(); });
    $("preset").addEventListener("change", () => {
      const name = $("preset").value;
      if (!name) { return; }
      const preset = c.presets[name];
      S.state.family = preset.family;
      for (const p of LENGTHS) { S.state[p] = preset.lengths[p]; }
      S.state.preset = name;
      syncControls();
      changed();
    });
    $("family").addEventListener("change", () => {
      S.state.family = $("family").value;
      for (const p of LENGTHS) {
        const free = c.families[S.state.family].indexOf(p) >= 0;
        if (!free) { S.state[p] = 0; } else if (!(Number(S.state[p]) > 0)) { S.state[p] = 1; }
      }
      if (S.state.family === "B1" && !(S.state.d3 > S.state.d4)) { S.state.d3 = 1.6 * S.state.d4; }
      S.state.preset = "";
      syncControls();
      changed();
    });
    for (const k of ["posture", "method", "resolution"]) {
      $(k).addEventListener("change", () => { S.state[k] = $(k).value; changed(); });
    }
    $("heat").addEventListener("change", () => { S.state.heat = $("heat").checked; changed(); });
    $("prove").addEventListener("click", prove);
    $("urdf").addEventListener("click", () => download("api/urdf?" + query(S.state), "orthorobots.urdf"));
    $("export-json").addEventListener("click", () => download("api/geometry?" + query(S.state), "section.json"));
    $("export-svg").addEventListener("click", exportSvg);
    $("export-png").addEventListener("click", exportPng);
    $("cli-copy").addEventListener("click", copyCli);
    const svg = $("section");
    svg.addEventListener("mousemove", (e) => hover(e, false));
    svg.addEventListener("click", (e) => hover(e, true));
  }

  // ---------------------------------------------------------------------------------------------- the section
  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG, name);
    for (const k of Object.keys(attrs)) { node.setAttribute(k, attrs[k]); }
    if (parent) { parent.appendChild(node); }
    return node;
  }

  function pathOf(lines, closed) {
    // Flat integer polylines [rho0, z0, rho1, z1, ...] -> one path's data (the pairs after a move are line-tos),
    // drawn in a group scaled by the drawing's unit and flipped to SVG's y down (gridTransform).
    let d = "";
    for (const line of lines) {
      if (line.length < 4) { continue; }
      d += "M" + line.join(" ") + (closed ? "Z" : "");
    }
    return d;
  }

  function gridTransform(g) { return "matrix(" + g.unit + " 0 0 " + (-g.unit) + " 0 0)"; }

  function niceStep(length) {
    const raw = length / 5;
    const power = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const f of [1, 2, 5, 10]) { if (f * power >= raw * 0.7) { return f * power; } }
    return 10 * power;
  }

  function heatImage(grid) {  // bytes: 0 where no IK solution reaches, else k^-1 in (0, 1] times 255
    const nr = grid.nr, nz = grid.nz;
    const canvas = document.createElement("canvas");
    canvas.width = nr;
    canvas.height = nz;
    const ctx = canvas.getContext("2d");
    const img = ctx.createImageData(nr, nz);
    for (let i = 0; i < nz; i++) {
      const row = (nz - 1 - i) * nr;  // canvas rows from the top (largest z)
      for (let j = 0; j < nr; j++) {
        const v = grid.values[row + j];
        const k = 4 * (i * nr + j);
        if (!(v > 0)) { img.data[k + 3] = 0; continue; }
        const [r, g, b] = viridis(v / 255);
        img.data[k] = r; img.data[k + 1] = g; img.data[k + 2] = b; img.data[k + 3] = 210;
      }
    }
    ctx.putImageData(img, 0, 0);
    return canvas.toDataURL();
  }

  const VIRIDIS = [[68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142], [31, 158, 137],
    [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37]];

  function viridis(v) {
    const x = Math.min(Math.max(v, 0), 1) * (VIRIDIS.length - 1);
    const i = Math.min(Math.floor(x), VIRIDIS.length - 2), t = x - i;
    return VIRIDIS[i].map((c, k) => Math.round(c + t * (VIRIDIS[i + 1][k] - c)));
  }

  function drawSection(g, heat) {
    const svg = $("section");
    const col = S.config.colors;
    const s = g.summary;
    const R = s.rho_max, m = 0.06 * R;
    const zmin = s.z_min, zmax = s.z_max;
    while (svg.firstChild) { svg.removeChild(svg.firstChild); }
    svg.setAttribute("viewBox", [-m, -zmax - m, R + 2 * m, zmax - zmin + 2 * m].join(" "));
    const w = R / 500;  // a line width in user units, for patterns
    const defs = el("defs", {}, svg);
    const hatch = el("pattern", {id: "hatch", patternUnits: "userSpaceOnUse", width: 12 * w, height: 12 * w,
      patternTransform: "rotate(45)"}, defs);
    el("line", {x1: 0, y1: 0, x2: 0, y2: 12 * w, stroke: col.REGULAR, "stroke-width": 2.2 * w}, hatch);
    const shades = {1: "#efefef", 2: col.TWO_SOLUTIONS, 3: "#d3d3d3", 4: col.FOUR_SOLUTIONS};
    const grid = gridTransform(g);
    const outlines = g.regions.map((region) => pathOf(region.rings, true));
    g.regions.forEach((region, k) => {
      el("path", {d: outlines[k], fill: shades[region.count] || "#ccc", "fill-rule": "evenodd", class: "region",
        "data-count": region.count, transform: grid}, svg);
    });
    if (heat && g.kinv) {  // the k^-1 grid, smoothed, clipped to the workspace (the regions' union)
      const clip = el("clipPath", {id: "reach"}, defs);
      for (const d of outlines) { el("path", {d: d, "clip-rule": "evenodd", transform: grid}, clip); }
      const k = g.kinv, hr = k.rho_step, hz = k.z_step;
      el("image", {href: heatImage(k), x: k.rho0 - hr / 2, y: -(k.z0 + (k.nz - 1) * hz + hz / 2), width: hr * k.nr,
        height: hz * k.nz, preserveAspectRatio: "none", opacity: 0.9, "clip-path": "url(#reach)"}, svg);
    }
    if ($("colorbar").hidden !== !heat) { $("colorbar").hidden = !heat; }
    // Axes: rho = 0 and z = 0, ticks in the design's units.
    const axes = el("g", {stroke: "#99a", "stroke-width": 0.6, "vector-effect": "non-scaling-stroke"}, svg);
    el("line", {x1: 0, y1: -zmax - m / 2, x2: 0, y2: -zmin + m / 2, "vector-effect": "non-scaling-stroke"}, axes);
    el("line", {x1: -m / 2, y1: 0, x2: R + m / 2, y2: 0, "vector-effect": "non-scaling-stroke"}, axes);
    const step = niceStep(Math.max(R, zmax - zmin)), font = 0.028 * Math.max(R, zmax - zmin);
    const labels = el("g", {fill: "#556", "font-size": font, "font-family": "DejaVu Sans, sans-serif"}, svg);
    for (let t = 0; t <= R + 1e-9 * R; t += step) {
      el("text", {x: t, y: -zmin + 0.75 * m, "text-anchor": "middle"}, labels).textContent = +t.toPrecision(6);
    }
    for (let t = Math.ceil(zmin / step) * step; t <= zmax + 1e-9 * R; t += step) {
      el("text", {x: -0.15 * m, y: -t + font / 3, "text-anchor": "end"}, labels).textContent = +t.toPrecision(6);
    }
    el("text", {x: R + 0.5 * m, y: -zmin + 0.75 * m, "text-anchor": "end", "font-style": "italic"},
      labels).textContent = "ρ";
    el("text", {x: -0.15 * m, y: -zmax - 0.35 * m, "text-anchor": "end", "font-style": "italic"},
      labels).textContent = "z";
    const line = (d, color, width, extra) => el("path", Object.assign({d: d, fill: "none", stroke: color,
      "stroke-width": width, "vector-effect": "non-scaling-stroke", "stroke-linejoin": "round"}, extra || {}), svg);
    const sq = g.squares;
    if (sq.regular.edge > 0) {
      const [c0, c1] = sq.regular.center, h = sq.regular.half;
      el("rect", {x: c0 - h, y: -(c1 + h), width: 2 * h, height: 2 * h, fill: "url(#hatch)", stroke: col.REGULAR,
        "stroke-width": 1.6, "vector-effect": "non-scaling-stroke", id: "regular-square"}, svg);
    }
    if (sq.rdw.edge > 0) {
      const [c0, c1] = sq.rdw.center, h = sq.rdw.half;
      el("rect", {x: c0 - h, y: -(c1 + h), width: 2 * h, height: 2 * h, fill: col.RDW, "fill-opacity": 0.45,
        stroke: col.RDW_EDGE, "stroke-width": 1.6, "vector-effect": "non-scaling-stroke", id: "rdw-square"}, svg);
    }
    line(pathOf(g.curves.kmin, false), col.KINV_LEVEL, 2.2, {"stroke-dasharray": "5 3", id: "kmin-curve",
      transform: grid});
    line(pathOf(g.curves.singular, false), col.SINGULAR, 1.6, {id: "singular-curves", transform: grid});
    line(pathOf(g.curves.boundary, false), col.WORKSPACE_EDGE, 1.8, {id: "boundary-curves", transform: grid});
    const dot = R / 110;
    for (const p of g.isolated) {
      el("circle", {cx: p[0], cy: -p[1], r: dot, fill: col.SINGULAR, stroke: "#000", "stroke-width": 0.6,
        "vector-effect": "non-scaling-stroke"}, svg);
    }
    for (const [name, color] of [["regular", col.REGULAR], ["rdw", col.RDW_EDGE]]) {
      const s2 = sq[name];
      if (!(s2.edge > 0)) { continue; }
      for (const t of s2.limits) {  // a diamond at each touching point
        const [x, y] = [t.point[0], -t.point[1]], r = 1.3 * dot;
        el("path", {d: "M" + (x - r) + " " + y + "L" + x + " " + (y - r) + "L" + (x + r) + " " + y + "L" + x + " " +
          (y + r) + "Z", fill: "#fff", stroke: color, "stroke-width": 1.6, "vector-effect": "non-scaling-stroke",
          class: "touch", "data-square": name, "data-kind": t.kind}, svg);
      }
      const [c0, c1] = s2.center;
      el("path", {d: "M" + (c0 - dot) + " " + (-c1) + "h" + 2 * dot + "M" + c0 + " " + (-c1 - dot) + "v" + 2 * dot,
        stroke: name === "rdw" ? "#0b4d1a" : "#000", "stroke-width": 1.6, "vector-effect": "non-scaling-stroke"}, svg);
    }
    if (g.m0) {
      el("circle", {cx: g.m0[0], cy: -g.m0[1], r: 1.4 * dot, fill: "none", stroke: col.M0, "stroke-width": 2,
        "vector-effect": "non-scaling-stroke", id: "m0"}, svg);
    }
    drawWitnesses();
    S.cursor = el("circle", {r: 0.8 * dot, fill: "none", stroke: "#000", "stroke-width": 1,
      "vector-effect": "non-scaling-stroke", visibility: "hidden"}, svg);
    showLegend(g);
  }

  function showLegend(g) {
    const col = S.config.colors;
    const items = [];
    for (const region of g.regions) {
      items.push(["area", {1: "#efefef", 2: col.TWO_SOLUTIONS, 3: "#d3d3d3", 4: col.FOUR_SOLUTIONS}[region.count],
        region.count + " IK solution" + (region.count > 1 ? "s" : "")]);
    }
    items.push(["line", col.WORKSPACE_EDGE, "workspace boundary"]);
    if (g.curves.singular.length) { items.push(["line", col.SINGULAR, "singular curves"]); }
    items.push(["line", col.KINV_LEVEL, "k⁻¹ = " + g.summary.kmin]);
    items.push(["area", col.REGULAR, "regular square"]);
    items.push(["area", col.RDW, "RDW"]);
    items.push(["area", "#fff", "◇ where a square touches its limit"]);
    if (g.m0) { items.push(["area", col.M0, "M0 (Step 1)"]); }
    const html = items.map(([kind, color, text]) => '<li><span class="swatch' +
      (kind === "line" ? " line" : "") + '" style="' + (kind === "line" ? "border-color:" : "background:") + color +
      '"></span>' + text + "</li>").join("");
    if (html !== S.legendHtml) { $("legend").innerHTML = S.legendHtml = html; }  // rebuilt when it changes
    const bar = $("colorbar").querySelector(".bar");
    if (!bar.style.background) {
      bar.style.background = "linear-gradient(to right, " + VIRIDIS.map((c) => "rgb(" + c.join(",") + ")").join(", ") +
        ")";
    }
  }

  function fmt(v, digits) { return v === null || v === undefined ? "—" : Number(v).toFixed(digits); }

  function row(id, name, text, value) {
    return '<tr><td>' + name + '</td><td class="num" id="r-' + id + '"' +
      (value === undefined ? "" : ' data-value="' + value + '"') + ">" + text + "</td></tr>";
  }

  function setText(node, text) {  // only when it changes (a text that stays costs no layout)
    if (node.textContent !== text) { node.textContent = text; }
  }

  const READOUT = [["eta", "η = a_RDW / ρmax"], ["a_rdw", "a_RDW"], ["a_regular", "a_regular"], ["rho_max", "ρmax"],
    ["ratio", "a_regular / ρmax"], ["type", "type"], ["two", "2-solution share"], ["cuspidal", "cuspidal"],
    ["connected", "well-connected"], ["rdw_limits", "RDW limited by"], ["regular_limits", "regular limited by"]];

  function showReadout(r, cli) {
    setText($("label"), r.label);
    const limits = (list) => Array.from(new Set(list)).join(", ") || "—";
    const cells = {eta: [fmt(r.eta, 6), r.eta], a_rdw: [fmt(r.a_rdw, 6), r.a_rdw],
      a_regular: [fmt(r.a_regular, 6), r.a_regular], rho_max: [fmt(r.rho_max, 6), r.rho_max],
      ratio: [fmt(r.regular_ratio, 6), r.regular_ratio], type: [r.type ? r.type : "none of the five"],
      two: [fmt(100 * r.two_solution_share, 1) + " %", r.two_solution_share], cuspidal: ["…"], connected: ["…"],
      rdw_limits: [limits(r.rdw_limited_by)], regular_limits: [limits(r.regular_limited_by)]};
    if (!$("r-regular_limits")) {  // the table's rows once (a refused design leaves one row)
      $("readout").tBodies[0].innerHTML = READOUT.map(([id, name]) => row(id, name, "")).join("");
    }
    for (const [id, [text, value]] of Object.entries(cells)) {
      const cell = $("r-" + id);
      setText(cell, text);
      if (value !== undefined) { cell.setAttribute("data-value", value); }
    }
    if ($("readout").title !== r.classification) { $("readout").title = r.classification; }
    setText($("cli"), cli);
    S.topology = null;
  }

  function showTopology() {
    const t = S.topology;
    if (!t || !$("r-cuspidal")) { return; }
    $("r-cuspidal").textContent = t.cuspidal ? "yes (" + t.cusps + " cusps)" : "no";
    $("r-connected").textContent = t.well_connected ? "yes" : "no";
  }

  function showError(message) {
    S.error = message;
    S.result = null;
    const svg = $("section");
    while (svg.firstChild) { svg.removeChild(svg.firstChild); }  // never a stale figure
    $("error").textContent = message;
    $("error").hidden = false;
    $("label").textContent = "refused design";
    $("readout").tBodies[0].innerHTML = row("eta", "η", "—");
    $("legend").innerHTML = S.legendHtml = "";
    if (viewer) { viewer.handle_command({type: "delete", path: "/meshcat/orthorobots"}); }
    S.robotKey = null;
  }

  // ------------------------------------------------------------------------------------------ hover and click
  function toData(event) {
    const svg = $("section");
    const p = svg.createSVGPoint();
    p.x = event.clientX;
    p.y = event.clientY;
    const q = p.matrixTransform(svg.getScreenCTM().inverse());
    return [q.x, -q.y];
  }

  function hover(event, click) {
    if (!S.result) { return; }
    const [rho, z] = toData(event);
    if (rho < 0) { return; }
    if (click && S.point && S.lastClick && S.lastClick[0] === rho && S.lastClick[1] === z) {
      S.poseIndex += 1;
      pose(S.point);
      return;
    }
    if (click) { S.lastClick = [rho, z]; S.poseIndex = 0; }
    pointLane({query: query(S.state), rho: rho, z: z, click: click});
  }

  function showPoint(p, click) {
    if (S.cursor) {
      S.cursor.setAttribute("cx", p.rho);
      S.cursor.setAttribute("cy", -p.z);
      S.cursor.setAttribute("visibility", "visible");
    }
    const deg = (a) => (a * 180 / Math.PI).toFixed(2) + "°";
    let html = '<b>(ρ, z) = (<span id="h-rho">' + p.rho.toFixed(4) + '</span>, <span id="h-z">' + p.z.toFixed(4) +
      '</span>)</b>: <span id="h-count">' + p.count + "</span> IK solution" + (p.count === 1 ? "" : "s");
    if (p.count) {
      html += '<table id="h-solutions"><tr><td></td><td>θ1</td><td>θ2</td><td>θ3</td><td>k⁻¹</td><td>det J</td></tr>';
      p.solutions.forEach((s, k) => {
        html += "<tr" + (click && k === S.poseIndex % p.count ? ' style="font-weight:bold"' : "") + "><td>" + (k + 1) +
          "</td><td>" + s.q.map(deg).join("</td><td>") + '</td><td class="kinv">' + s.kinv.toFixed(4) + "</td><td>" +
          (s.det_sign > 0 ? "> 0" : "< 0") + "</td></tr>";
      });
      html += "</table>";
    }
    $("hover").innerHTML = html;
  }

  async function pose(p) {
    if (!p.count) { return; }
    const k = S.poseIndex % p.count;
    showPoint(p, true);
    const response = await fetch("api/scene?" + query(S.state) + "&q=" + p.solutions[k].q.join(",") + "&client=" +
      client);
    if (!response.ok) { return; }
    applyFrames(await response.arrayBuffer());
    viewer.render();
    S.posed = {index: k, q: p.solutions[k].q};
  }

  // --------------------------------------------------------------------------------------------------- actions
  function download(url, name) {
    const a = document.createElement("a");
    a.href = url;
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
  }

  function svgText() {
    const svg = $("section").cloneNode(true);
    svg.setAttribute("xmlns", SVG);
    const box = $("section").getBoundingClientRect();
    svg.setAttribute("width", Math.round(box.width));
    svg.setAttribute("height", Math.round(box.height));
    return new XMLSerializer().serializeToString(svg);
  }

  function exportSvg() {
    const url = URL.createObjectURL(new Blob([svgText()], {type: "image/svg+xml"}));
    download(url, "section.svg");
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  function exportPng() {
    const box = $("section").getBoundingClientRect();
    const img = new Image();
    const url = URL.createObjectURL(new Blob([svgText()], {type: "image/svg+xml"}));
    img.onload = () => {
      const canvas = document.createElement("canvas");
      canvas.width = 2 * Math.round(box.width);
      canvas.height = 2 * Math.round(box.height);
      const ctx = canvas.getContext("2d");
      ctx.fillStyle = "#fff";
      ctx.fillRect(0, 0, canvas.width, canvas.height);
      ctx.drawImage(img, 0, 0, canvas.width, canvas.height);
      URL.revokeObjectURL(url);
      canvas.toBlob((blob) => {
        const png = URL.createObjectURL(blob);
        download(png, "section.png");
        setTimeout(() => URL.revokeObjectURL(png), 1000);
      });
    };
    img.src = url;
  }

  function copyCli() {
    const text = $("cli").textContent;
    const done = () => { $("cli-copy").textContent = "copied"; setTimeout(() => { $("cli-copy").textContent = "CLI"; },
      1200); };
    if (navigator.clipboard && window.isSecureContext) {
      navigator.clipboard.writeText(text).then(done, () => fallbackCopy(text, done));
    } else { fallbackCopy(text, done); }
  }

  function fallbackCopy(text, done) {
    const area = document.createElement("textarea");
    area.value = text;
    document.body.appendChild(area);
    area.select();
    try { document.execCommand("copy"); done(); } catch (e) { console.warn("copy", e); }
    area.remove();
  }

  async function prove() {
    const q = query(S.state);
    $("prove").disabled = true;
    $("proof-status").textContent = "starting the proof…";
    $("proof-status").className = "running";
    const start = await getJson("api/prove?" + q, {method: "POST"});
    if (!start.ok) {
      $("proof-status").textContent = start.error;
      $("prove").disabled = false;
      return;
    }
    const poll = async () => {
      const st = await getJson("api/prove?job=" + start.job);
      S.proof = st;
      showProof(st, q);
      if (st.running) { setTimeout(poll, 250); } else { $("prove").disabled = false; }
    };
    poll();
  }

  function showProof(st, q) {
    const stale = q !== query(S.state) ? " (for the design it was started on)" : "";
    const status = $("proof-status");
    if (st.error) {
      status.textContent = st.error;
      status.className = "refuted";
    } else if (st.status) {
      status.textContent = st.status + stale;
      status.className = st.status;
    } else {
      status.textContent = "proving the " + (st.phase === "rdw" ? "RDW" : st.phase) + " square… " +
        st.seconds.toFixed(1) + " s" + stale;
      status.className = "running";
    }
    let html = "";
    for (const name of ["regular", "rdw"]) {
      const s = st.squares[name];
      if (!s) { continue; }
      let text = (name === "rdw" ? "RDW" : "regular") + ": " + s.status;
      if (s.status === "running" && s.boxes) { text += " (" + s.boxes + " boxes)"; }
      if (s.boxes && s.status !== "running") { text += " — " + s.boxes + " boxes, " + s.seconds.toFixed(2) + " s"; }
      if (s.witness) { text += "; witness (ρ, z) = (" + s.witness[0].toFixed(5) + ", " + s.witness[1].toFixed(5) + ")"; }
      html += '<div class="' + s.status + '" id="proof-' + name + '" title="' + (s.claim || "") + '">' + text + "</div>";
    }
    $("proof-squares").innerHTML = html;
    drawWitnesses();
  }

  function drawWitnesses() {  // a refuted square's witness point, on the section of the design it refutes
    const old = $("witnesses");
    if (old) { old.remove(); }
    const st = S.proof;
    if (!st || !S.result || st.query !== S.result.query) { return; }
    const R = S.result.geometry.summary.rho_max, r = R / 70;
    const g = el("g", {id: "witnesses", stroke: S.config.colors.SINGULAR, "stroke-width": 2.4,
      "vector-effect": "non-scaling-stroke"}, $("section"));
    for (const name of ["regular", "rdw"]) {
      const w = st.squares[name] && st.squares[name].witness;
      if (!w) { continue; }
      el("path", {d: "M" + (w[0] - r) + " " + (-w[1] - r) + "l" + 2 * r + " " + 2 * r + "M" + (w[0] - r) + " " +
        (-w[1] + r) + "l" + 2 * r + " " + -2 * r, "vector-effect": "non-scaling-stroke", class: "witness"}, g);
    }
  }

  // A WebGL renderer without shadows (the studio casts none), and without multisampling when WebGL runs in software
  // (SwiftShader: headless browsers, machines without a GPU), where it costs a large part of every frame.
  function renderer() {
    let software = false;
    try {
      const gl = document.createElement("canvas").getContext("webgl");
      const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
      software = !!info && /swiftshader|llvmpipe|software/i.test(gl.getParameter(info.UNMASKED_RENDERER_WEBGL));
    } catch (e) { software = false; }
    const r = new MeshCat.THREE.WebGLRenderer({antialias: !software, alpha: true});
    $("viewer").appendChild(r.domElement);
    S.softwareGL = software;
    return r;
  }

  // ------------------------------------------------------------------------------------------------------ start
  async function start() {
    S.config = await getJson("api/config");
    const url = readUrl();
    const c = S.config;
    const preset = url.preset && c.presets[url.preset] ? c.presets[url.preset] : null;
    const state = {family: url.family || (preset ? preset.family : "C"), kmin: Number(url.kmin || 0.25),
      method: url.method || "global", posture: url.posture || "any", resolution: Number(url.resolution || 64),
      preset: url.preset || "", heat: url.field === "kinv"};
    for (const p of LENGTHS) {
      state[p] = url[p] !== undefined ? Number(url[p]) : (preset ? preset.lengths[p] : 0);
    }
    if (!c.families[state.family]) { state.family = "general"; }
    if (!Object.keys(url).some((k) => LENGTHS.indexOf(k) >= 0) && !preset) {
      Object.assign(state, c.presets["fig12-C"].lengths, {family: "C", preset: "fig12-C"});
    }
    S.state = state;
    S.svgText = svgText;
    setupControls();
    syncControls();
    viewer = new MeshCat.Viewer($("viewer"), true, renderer());
    S.viewer = viewer;
    // meshcat sizes its canvas to the window's height: size it to its box instead, now and on every resize.
    const fit = () => viewer.set_3d_pane_size($("viewer").clientWidth, $("viewer").clientHeight);
    new ResizeObserver(fit).observe($("viewer"));
    window.addEventListener("resize", fit);
    changed();
  }

  start();
})();
