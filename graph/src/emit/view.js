// fgc view: draws the embedded schedule (the JSON contract plus the `view` extras of
// graph/src/emit/view.rs) on canvases, so a 30,000-submission schedule draws as fast as a small
// one. Every block and heap rectangle drawn is also recorded, and after the first draw the page
// writes a self-check (what it drew, how long it took, any error) into #fgc-selfcheck for the
// browser tests (tests/view_page.rs).
"use strict";
(function () {
  const started = performance.now();
  const D = JSON.parse(document.getElementById("fgc-draw").textContent);
  const subs = D.submissions;
  const n = subs.pass.length;
  const lanes = D.lanes;
  const T = D.transients;
  const FRAME_COLOURS = ["#7aa6e0", "#e6a15c", "#7cc48a", "#c58bd6"];
  const LEFT = 78; // lane labels
  const MIB = 1024 * 1024;
  const unitSized = D.sizing !== "report";
  const $ = (id) => document.getElementById(id);
  const esc = (v) => String(v).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
  const frameColour = (f) => FRAME_COLOURS[f % FRAME_COLOURS.length];
  const fmtTime = (t) => (unitSized ? `${+t.toFixed(2)} u` : `${t.toFixed(3)} ms`);
  const fmtBytes = (b) => (b >= MIB ? `${(b / MIB).toFixed(2)} MiB` : `${(b / 1024).toFixed(1)} KiB`);
  const range = (r) => (r ? `${r[0]}..${r[0] + r[1]}` : "all");
  const passName = (s) => D.passes[subs.pass[s]];
  const round3 = (v) => Math.round(v * 1000) / 1000; // what the self-check records

  // Per lane, its submissions in submission order: an in-order queue, so also in start order.
  const byLane = lanes.map(() => []);
  for (let s = 0; s < n; s++) byLane[subs.lane[s]].push(s);
  const waits = D.waits;

  // The details: the contract and declared accesses, parsed when first asked for.
  let details = null;
  function full() {
    const el = $("fgc-details");
    if (!details && el) details = JSON.parse(el.textContent);
    return details;
  }

  const selfcheck = { errors: window.fgcErrors, submissions: n, phases_ms: { script: started, parsed: performance.now() } };
  const phase = (name) => { selfcheck.phases_ms[name] = performance.now(); };
  let selected = null; // {type: "submission"|"instance"|"pass", index|name}

  function canvasOf(canvas, width, height) {
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    canvas.style.width = `${width}px`;
    canvas.style.height = `${height}px`;
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.font = "11px system-ui, Helvetica, Arial, sans-serif";
    return ctx;
  }

  // The first submission of `lane` whose span ends at or after t.
  function firstEndingAfter(lane, t) {
    const list = byLane[lane];
    let lo = 0, hi = list.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (subs.end[list[mid]] < t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  // ---- timeline: an overview of everything above a zoomable detail window ----
  const timeline = { width: 0, t0: 0, t1: Math.max(D.makespan, 1e-9) };
  const OV_LANE = 16, DT_LANE = 46, DT_BLOCK = 34, AXIS = 18;

  function drawOverview() {
    const w = timeline.width;
    const ctx = canvasOf($("overview"), w, lanes.length * OV_LANE + 4);
    const scale = (w - LEFT - 8) / Math.max(D.makespan, 1e-9);
    const blocks = [];
    ctx.fillStyle = "#222";
    lanes.forEach((q, l) => ctx.fillText(q, 6, l * OV_LANE + 13));
    // One fill colour at a time: setting a canvas colour parses it, which costs more than the fill.
    for (let c = 0; c < FRAME_COLOURS.length; c++) {
      ctx.fillStyle = FRAME_COLOURS[c];
      for (let s = 0; s < n; s++) {
        if (subs.frame[s] % FRAME_COLOURS.length !== c) continue;
        const x = LEFT + subs.start[s] * scale, bw = (subs.end[s] - subs.start[s]) * scale;
        ctx.fillRect(x, subs.lane[s] * OV_LANE + 3, Math.max(bw - (bw > 3 ? 1 : 0), 0.5), OV_LANE - 4);
        blocks.push([s, subs.lane[s], round3(x), round3(bw)]);
      }
    }
    // The detail window.
    ctx.strokeStyle = "#c00";
    ctx.lineWidth = 1.5;
    const wx = LEFT + timeline.t0 * scale;
    ctx.strokeRect(wx, 1, Math.max((timeline.t1 - timeline.t0) * scale, 2), lanes.length * OV_LANE + 2);
    timeline.ovScale = scale;
    return { left: LEFT, scale, blocks };
  }

  function drawDetail() {
    const w = timeline.width;
    const h = AXIS + lanes.length * DT_LANE + 4;
    const ctx = canvasOf($("detail"), w, h);
    const { t0, t1 } = timeline;
    const scale = (w - LEFT - 8) / (t1 - t0);
    const x = (t) => LEFT + (t - t0) * scale;
    const laneY = (l) => AXIS + l * DT_LANE + (DT_LANE - DT_BLOCK) / 2;
    lanes.forEach((q, l) => {
      ctx.fillStyle = l % 2 ? "#fbf7f1" : "#f4f6fa";
      ctx.fillRect(0, AXIS + l * DT_LANE, w, DT_LANE);
      ctx.fillStyle = "#222";
      ctx.fillText(q, 6, AXIS + l * DT_LANE + DT_LANE / 2 + 4);
    });
    // Axis: about one tick per 100 px, at a round step.
    const raw = 100 / scale, step = Math.pow(10, Math.floor(Math.log10(raw)));
    const tick = [1, 2, 5, 10].map((k) => k * step).find((k) => k >= raw);
    ctx.fillStyle = "#666";
    ctx.strokeStyle = "#ddd";
    for (let t = Math.ceil(t0 / tick) * tick; t <= t1; t += tick) {
      ctx.fillRect(x(t), AXIS - 4, 1, 4);
      ctx.fillText(fmtTime(t), x(t) + 2, AXIS - 6);
    }
    ctx.save();
    ctx.beginPath();
    ctx.rect(LEFT, 0, w - LEFT, h);
    ctx.clip();
    const drawn = [];
    byLane.forEach((list, l) => {
      for (let i = firstEndingAfter(l, t0); i < list.length && subs.start[list[i]] <= t1; i++) {
        const s = list[i], frame = subs.frame[s];
        const bx = x(subs.start[s]), bw = Math.max((subs.end[s] - subs.start[s]) * scale, 1), y = laneY(l);
        ctx.fillStyle = frameColour(frame);
        ctx.fillRect(bx, y, bw, DT_BLOCK);
        const chosen = selected && selected.type === "submission" && selected.index === s;
        ctx.strokeStyle = chosen ? "#c00" : "#333";
        ctx.lineWidth = chosen ? 2.5 : 0.6;
        ctx.strokeRect(bx, y, bw, DT_BLOCK);
        const barriers = subs.barriers[s];
        if (barriers) {
          ctx.fillStyle = "#333";
          ctx.fillRect(bx, y, Math.min(3, bw), DT_BLOCK);
        }
        if (bw > 34) {
          ctx.save();
          ctx.beginPath();
          ctx.rect(bx, y, bw - 3, DT_BLOCK);
          ctx.clip();
          ctx.fillStyle = "#111";
          ctx.fillText(passName(s), bx + 6, y + 14);
          ctx.fillStyle = "#333";
          const long = `f${frame}${barriers ? ` · ${barriers} barrier${barriers > 1 ? "s" : ""}` : ""}`;
          const fits = ctx.measureText(long).width < bw - 9;
          ctx.fillText(fits ? long : `f${frame}${barriers ? ` · ${barriers}b` : ""}`, bx + 6, y + 28);
          ctx.restore();
        }
        drawn.push(s);
      }
    });
    // Waits: an arrow from the signaller's end to the waiter's start, where either is in view.
    const arrows = [];
    ctx.strokeStyle = "#444";
    ctx.fillStyle = "#444";
    ctx.lineWidth = 1.2;
    for (const [from, to] of waits) {
      const a = subs.end[from], b = subs.start[to];
      if (Math.max(a, b) < t0 || Math.min(a, b) > t1) continue;
      const ya = laneY(subs.lane[from]), yb = laneY(subs.lane[to]);
      const [y0, y1] = ya < yb ? [ya + DT_BLOCK, yb] : [ya, yb + DT_BLOCK];
      const x0 = x(a), x1 = x(b);
      ctx.beginPath();
      ctx.moveTo(x0, y0);
      ctx.lineTo(x1, y1);
      ctx.stroke();
      const angle = Math.atan2(y1 - y0, x1 - x0);
      ctx.beginPath();
      ctx.moveTo(x1, y1);
      ctx.lineTo(x1 - 8 * Math.cos(angle - 0.4), y1 - 8 * Math.sin(angle - 0.4));
      ctx.lineTo(x1 - 8 * Math.cos(angle + 0.4), y1 - 8 * Math.sin(angle + 0.4));
      ctx.fill();
      arrows.push([from, to]);
    }
    ctx.restore();
    timeline.dtScale = scale;
    return { t0, t1, blocks: drawn, waits: arrows };
  }

  function drawTimeline() {
    const overview = drawOverview();
    const detail = drawDetail();
    return { overview, detail };
  }

  function setWindow(t0, t1) {
    const span = Math.max(D.makespan, 1e-9);
    const width = Math.min(Math.max(t1 - t0, span / 1e6), span);
    t0 = Math.min(Math.max(t0, 0), span - width);
    timeline.t0 = t0;
    timeline.t1 = t0 + width;
    return drawTimeline();
  }

  // The block under a point of the detail canvas, or -1.
  function blockAt(px, py) {
    const l = Math.floor((py - AXIS) / DT_LANE);
    if (l < 0 || l >= lanes.length || px < LEFT) return -1;
    const t = timeline.t0 + (px - LEFT) / timeline.dtScale;
    const list = byLane[l];
    const i = firstEndingAfter(l, t);
    if (i < list.length && subs.start[list[i]] <= t + 1 / timeline.dtScale) return list[i];
    return -1;
  }

  // ---- memory: one strip per heap, submission order left to right, offset top to bottom ----
  // A resource keeps its hue in every frame (24 hues, a golden angle apart from one resource to
  // the next); frames differ in lightness. Few colours, so each heap sets each colour once.
  const HUES = 24;
  const colourKey = (resource, frame) => ((resource * 7) % HUES) * 3 + (frame % 3);
  const colourOfKey = (key) => `hsl(${Math.floor(key / 3) * (360 / HUES)}, 55%, ${62 + (key % 3) * 8}%)`;

  function drawHeaps() {
    const container = $("heaps");
    container.textContent = "";
    const w = timeline.width, H = 120, cw = (w - 8) / Math.max(n, 1);
    const perHeap = D.heaps.map(() => []);
    for (let k = 0; k < T.id.length; k++) if (perHeap[T.heap[k]]) perHeap[T.heap[k]].push(k);
    const recorded = [];
    D.heaps.forEach((heap, h) => {
      const div = document.createElement("div");
      div.className = "heap";
      div.innerHTML = `<h3>heap ${h} (${esc(heap.kind)}): ${fmtBytes(heap.bytes)}, ${perHeap[h].length} transient instances</h3>`;
      const canvas = document.createElement("canvas");
      div.appendChild(canvas);
      container.appendChild(div);
      const ctx = canvasOf(canvas, w, H);
      ctx.fillStyle = "#f7f7f7";
      ctx.fillRect(0, 0, w, H);
      const rects = [];
      const bytes = Math.max(heap.bytes, 1);
      const outlines = new Path2D();
      const byColour = new Map();
      for (const k of perHeap[h]) {
        const key = colourKey(T.resource[k], T.frame[k]);
        if (!byColour.has(key)) byColour.set(key, []);
        byColour.get(key).push(k);
      }
      for (const [key, members] of byColour) {
        ctx.fillStyle = colourOfKey(key);
        for (const k of members) {
          const x = 4 + T.first[k] * cw, rw = (T.last[k] - T.first[k] + 1) * cw;
          const y = (T.offset[k] / bytes) * H, rh = (T.bytes[k] / bytes) * H;
          ctx.fillRect(x, y, Math.max(rw, 1), Math.max(rh, 1));
          if (rw > 4 && rh > 4) outlines.rect(x, y, rw, rh);
          rects.push({ k, x, y, w: rw, h: rh });
          recorded.push([T.id[k], h, T.offset[k], T.bytes[k], round3(x), round3(y), round3(rw), round3(rh)]);
        }
      }
      ctx.strokeStyle = "rgba(0,0,0,0.45)";
      ctx.lineWidth = 0.6;
      ctx.stroke(outlines);
      if (selected && selected.type === "submission") {
        ctx.fillStyle = "rgba(200,0,0,0.8)";
        ctx.fillRect(4 + (selected.index + 0.5) * cw - 0.5, 0, 1, H);
      }
      canvas.addEventListener("mousemove", (e) => {
        const k = rectAt(rects, e.offsetX, e.offsetY);
        if (k < 0) return hideTip();
        showTip(e, `${T.id[k]}\n${fmtBytes(T.bytes[k])} at offset ${T.offset[k]}\nsubmissions ${T.first[k]}..${T.last[k]}`);
      });
      canvas.addEventListener("mouseleave", hideTip);
      canvas.addEventListener("click", (e) => {
        const k = rectAt(rects, e.offsetX, e.offsetY);
        if (k >= 0) select({ type: "instance", index: k });
      });
    });
    return { left: 4, column: cw, height: H, rects: recorded };
  }

  function rectAt(rects, px, py) {
    for (let k = rects.length - 1; k >= 0; k--) {
      const r = rects[k];
      if (px >= r.x && px <= r.x + Math.max(r.w, 1) && py >= r.y && py <= r.y + Math.max(r.h, 1)) return r.k;
    }
    return -1;
  }

  function drawTotals() {
    const st = D.stats || {};
    const rows = [
      ["aliased (sum of heaps)", st.transient_bytes_aliased],
      ["lower bound", st.transient_bytes_lower_bound],
      ["unaliased", st.transient_bytes_unaliased],
    ];
    const most = Math.max(1, ...rows.map((r) => r[1] || 0));
    $("totals").innerHTML = rows.map(([label, bytes]) =>
      `<tr><td>${label}</td><td><span class="bar" style="width:${Math.round(((bytes || 0) / most) * 240)}px"></span>${fmtBytes(bytes || 0)}</td></tr>`).join("");
  }

  function drawCulled() {
    const culled = D.culled;
    $("culled-title").textContent = `Culled passes (${culled.length})`;
    $("culled").innerHTML = culled.length
      ? culled.map((c, k) => `<li data-k="${k}"><b>${esc(D.passes[c.pass])}</b>: ${esc(c.reason)}</li>`).join("")
      : `<li class="note">none</li>`;
    return $("culled").querySelectorAll("li[data-k]").length;
  }

  // ---- details ----
  function table(head, rows) {
    if (!rows.length) return `<p class="note">none</p>`;
    return `<table><tr>${head.map((h) => `<th>${h}</th>`).join("")}</tr>${rows.map((r) => `<tr>${r.map((c) => `<td>${c}</td>`).join("")}</tr>`).join("")}</table>`;
  }
  const kv = (rows) => `<table class="kv">${rows.map(([k, v]) => `<tr><th>${k}</th><td>${v}</td></tr>`).join("")}</table>`;

  const usage = (a) => `<span class="${a.write ? "write" : ""}">${esc(a.usage)}</span>`;

  function declared(p) {
    return table(["resource", "usage", "mips", "layers"], (p ? p.accesses : []).map((a) => [
      esc(a.resource) + (a.previous ? " (previous)" : ""), usage(a),
      `${a.mips[0]}..${a.mips[0] + a.mips[1]}`, `${a.layers[0]}..${a.layers[0] + a.layers[1]}`,
    ]));
  }

  function submissionDetails(s, F) {
    const sub = F.schedule.submissions[s], p = F.passes[subs.pass[s]], gpu = subs.gpu_ms[s];
    const time = unitSized ? "not measured (no --report): one unit" : gpu == null ? "no time in the report" : `${gpu.toFixed(3)} ms`;
    const waitText = waits.filter((w) => w[1] === s).map(([from]) => {
      const w = (sub.waits || []).find((w) => w.queue === F.schedule.submissions[from].queue) || {};
      return `${esc(w.queue)} signal ${w.signal} (#${from} ${esc(passName(from))})`;
    }).join("<br>") || "none";
    return `<h3>${esc(sub.pass)} <span class="note">(${esc(p.kind)})</span></h3>` + kv([
      ["submission", `#${s}, frame ${sub.frame}, ${esc(sub.queue)}`],
      ["GPU time", time],
      ["simulated", `${fmtTime(subs.start[s])} to ${fmtTime(subs.end[s])}`],
      ["waits for", waitText],
      ["signals", sub.signal != null ? `${esc(sub.queue)} signal ${sub.signal}` : "none"],
      ["culled", "no (scheduled)"],
    ]) + `<h4>Barriers before it (${(sub.barriers || []).length})</h4>` +
      table(["instance", "from", "to", "mips", "layers"], (sub.barriers || []).map((b) =>
        [esc(b.instance), esc(b.from), esc(b.to), range(b.mips), range(b.layers)])) +
      `<h4>Accesses</h4>` +
      table(["instance", "usage", "mips", "layers"], (sub.accesses || []).map((a) =>
        [esc(a.instance), usage(a), range(a.mips), range(a.layers)])) +
      `<h4>Declared accesses</h4>` + declared(p);
  }

  function passDetails(pass, F) {
    const p = F.passes[pass], c = D.culled.find((c) => c.pass === pass);
    return `<h3>${esc(D.passes[pass])} <span class="note">(${esc(p.kind)})</span></h3>` + kv([
      ["queue", esc(p.queue)],
      ["culled", c ? `yes: ${esc(c.reason)}` : "no"],
      ["GPU time", "none (not scheduled)"],
    ]) + `<h4>Declared accesses</h4>` + declared(p);
  }

  function instanceDetails(k, F) {
    const r = F.schedule.resources[T.contract[k]], first = T.first[k], last = T.last[k];
    const users = [];
    for (let s = first; s <= last && s < n; s++) {
      for (const a of F.schedule.submissions[s].accesses || []) {
        if (a.instance === r.id) users.push([`#${s}`, esc(passName(s)), usage(a)]);
      }
    }
    return `<h3>${esc(r.id)}</h3>` + kv([
      ["resource", `${esc(r.resource)} (${esc(r.kind)}, ${esc(r.lifetime)})`],
      ["bytes", `${r.bytes} (${fmtBytes(r.bytes)})`],
      ["placement", `heap ${r.heap}, offset ${r.offset}`],
      ["lifetime", `#${first} ${esc(passName(first))} to #${last} ${esc(passName(last))}`],
    ]) + `<h4>Accessed by</h4>` + table(["", "pass", "usage"], users);
  }

  function select(what) {
    selected = what;
    const F = full();
    $("details").innerHTML = !F ? `<p class="note">the details are still loading</p>`
      : what.type === "submission" ? submissionDetails(what.index, F)
        : what.type === "instance" ? instanceDetails(what.index, F) : passDetails(what.pass, F);
    drawTimeline();
    drawHeaps();
  }

  // ---- tooltips and input ----
  const tip = $("tooltip");
  function showTip(e, text) {
    tip.textContent = text;
    tip.hidden = false;
    tip.style.left = `${e.clientX + 12}px`;
    tip.style.top = `${e.clientY + 12}px`;
  }
  function hideTip() { tip.hidden = true; }

  function wireInput() {
    const detail = $("detail"), overview = $("overview");
    let drag = null;
    detail.addEventListener("mousedown", (e) => { drag = { x: e.clientX, t0: timeline.t0, t1: timeline.t1, moved: false }; });
    window.addEventListener("mouseup", () => { drag = null; });
    detail.addEventListener("mousemove", (e) => {
      if (drag && e.buttons) {
        const dt = (e.clientX - drag.x) / timeline.dtScale;
        if (Math.abs(e.clientX - drag.x) > 2) drag.moved = true;
        setWindow(drag.t0 - dt, drag.t1 - dt);
        return;
      }
      const s = blockAt(e.offsetX, e.offsetY);
      if (s < 0) return hideTip();
      const gpu = subs.gpu_ms[s];
      showTip(e, `${passName(s)}  #${s}\nframe ${subs.frame[s]}, ${lanes[subs.lane[s]]}\n${subs.barriers[s]} barrier(s) before it\n` +
        (unitSized ? "unit cost (no report)" : gpu == null ? "no measured time" : `GPU ${gpu.toFixed(3)} ms`));
    });
    detail.addEventListener("mouseleave", hideTip);
    detail.addEventListener("click", (e) => {
      if (drag && drag.moved) return;
      const s = blockAt(e.offsetX, e.offsetY);
      if (s >= 0) select({ type: "submission", index: s });
    });
    detail.addEventListener("wheel", (e) => {
      e.preventDefault();
      const at = timeline.t0 + (e.offsetX - LEFT) / timeline.dtScale;
      const k = e.deltaY > 0 ? 1.25 : 0.8;
      setWindow(at - (at - timeline.t0) * k, at + (timeline.t1 - at) * k);
    }, { passive: false });
    const centre = (e) => {
      const t = (e.offsetX - LEFT) / timeline.ovScale, half = (timeline.t1 - timeline.t0) / 2;
      setWindow(t - half, t + half);
    };
    overview.addEventListener("mousedown", centre);
    overview.addEventListener("mousemove", (e) => { if (e.buttons) centre(e); });
    const zoom = (k) => {
      const mid = (timeline.t0 + timeline.t1) / 2, half = ((timeline.t1 - timeline.t0) / 2) * k;
      setWindow(mid - half, mid + half);
    };
    $("zoom-in").onclick = () => zoom(0.5);
    $("zoom-out").onclick = () => zoom(2);
    $("zoom-fit").onclick = () => setWindow(0, D.makespan);
    $("culled").addEventListener("click", (e) => {
      const li = e.target.closest("li[data-k]");
      if (li) select({ type: "pass", pass: D.culled[+li.dataset.k].pass });
    });
    let resizing = 0;
    window.addEventListener("resize", () => {
      clearTimeout(resizing);
      resizing = setTimeout(() => { layout(); drawTimeline(); drawHeaps(); }, 100);
    });
  }

  function layout() {
    timeline.width = Math.max(400, document.querySelector("main").clientWidth);
  }

  // The first window: about 60 px for a typical block, around the start of frame 1 so frame
  // 0's async tail is seen beside frame 1's graphics work.
  function initialWindow() {
    const lengths = [];
    for (let s = 0; s < n; s += Math.max(1, Math.floor(n / 1000))) lengths.push(subs.end[s] - subs.start[s]);
    lengths.sort((a, b) => a - b);
    const typical = lengths[lengths.length >> 1] || 1;
    const width = ((timeline.width - LEFT) / 60) * typical;
    const second = subs.frame.indexOf(1);
    const centre = second >= 0 ? subs.start[second] : width / 2;
    return [centre - width / 2, centre + width / 2];
  }

  function summary() {
    const st = D.stats || {};
    const frameTime = unitSized ? `${D.frame_ms.toFixed(2)} units per frame (unit cost per submission; give --report for measured times)`
      : `${D.frame_ms.toFixed(3)} ms per frame on two queues, simulated from ${esc(D.report || "the report")}`;
    $("legend").innerHTML = "colour = frame:" + Array.from({ length: D.frames }, (_, f) =>
      `<span class="swatch" style="background:${frameColour(f)}"></span>${f}`).join("");
    $("summary").innerHTML = `${st.passes} passes per frame, ${st.culled} culled · ${D.frames} frame(s) unrolled · ` +
      `${n} submissions · ${st.barriers} barriers · ${st.cross_queue_waits} cross-queue waits · ${frameTime}`;
  }

  try {
    layout();
    summary();
    const drawn = setWindow(...initialWindow());
    phase("timeline");
    drawTotals();
    selfcheck.heaps = drawHeaps();
    phase("heaps");
    selfcheck.culled = drawCulled();
    phase("culled");
    selfcheck.lanes = lanes;
    selfcheck.overview = drawn.overview;
    selfcheck.detail = drawn.detail;
    wireInput();
    // `page.html#s=12` opens with submission 12 selected, once its details are read.
    const hash = /^#s=(\d+)$/.exec(location.hash);
    if (hash && +hash[1] < n) window.addEventListener("load", () => select({ type: "submission", index: +hash[1] }));
  } catch (e) {
    window.fgcErrors.push(`render failed: ${e && e.stack ? e.stack : e}`);
  }
  selfcheck.render_ms = performance.now();
  const out = document.createElement("script");
  out.type = "application/json";
  out.id = "fgc-selfcheck";
  out.textContent = JSON.stringify(selfcheck).replace(/</g, "\\u003c");
  document.body.appendChild(out);
  // When the rest (the details block) has been read too.
  window.addEventListener("load", () => { out.dataset.loadedMs = performance.now().toFixed(1); });
})();
