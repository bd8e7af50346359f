// Stargazer camera monitor: plain JavaScript, no build step.
// State comes from GET /state and the server-sent events of GET /events; controls go to POST /control.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const SVGNS = "http://www.w3.org/2000/svg";
  const CUE_WINDOW_S = 30;
  const CUE_COLORS = {
    raise_hand: "#4C72B0", point_left: "#55A868", point_right: "#2E8B57", two_hand_point: "#8172B3",
    sweep: "#C44E52", hand_hidden: "#333333", speech_tight: "#E9A23B", speech_high: "#2A9D8F",
    speech_normal: "#777777", facing_camera: "#937860", subject_lost: "#DA8BC3",
  };

  const st = {
    tree: null, statuses: {}, blackboard: {}, t: null, paused: false,
    cueIntervals: {},   // cue -> [[t0, t1], ...]
    activeFlags: {},
    frameWanted: 0, frameShown: 0, frameLoading: false,
    ticks: 0,
  };
  window.stargazerMonitor = st; // for debugging and tests

  // ------------------------------------------------------------------ shot icons (same as the video overlay)
  const ICONS = {
    instructor: '<circle cx="50" cy="36" r="19"/><path d="M14 98 A36 36 0 0 1 86 98 Z"/>',
    action:
      '<g id="hand"><ellipse cx="28" cy="68" rx="11" ry="14"/>' +
      '<path d="M20.5 60 L18 30 M25.5 60 L25 22 M30.5 60 L31 22 M35.5 60 L38 30" stroke-width="4.5" stroke-linecap="round" fill="none"/>' +
      '<path d="M19 70 L9 50" stroke-width="4.5" stroke-linecap="round" fill="none"/></g>' +
      '<use href="#hand" transform="translate(100 0) scale(-1 1)"/>',
    object:
      '<circle cx="20" cy="62" r="13"/><path d="M25 55 L52 42" stroke-width="6" stroke-linecap="round" fill="none"/>' +
      '<path d="M62 42 h24 v24 h-24 Z M62 42 l8 -8 h24 l-8 8 M86 42 l8 -8 v24 l-8 8" stroke-width="3" fill="none"/>',
    orbit:
      '<circle cx="50" cy="50" r="8"/>' +
      '<path d="M84 58 A36 22 0 1 1 80 36" stroke-width="5" fill="none"/><path d="M92 30 L78 46 L72 28 Z"/>',
    truck:
      '<rect x="22" y="20" width="40" height="30"/><path d="M62 30 L80 20 L80 50 L62 40 Z"/>' +
      '<path d="M14 76 H86" stroke-width="5" fill="none"/><path d="M6 76 L20 66 L20 86 Z M94 76 L80 66 L80 86 Z"/>',
    unknown: '<text x="50" y="72" text-anchor="middle" font-size="64" font-weight="700" stroke="none">?</text>',
  };

  function setShot(shot) {
    if (!shot) return;
    const kind = ICONS[shot.kind] ? shot.kind : "unknown";
    const icon = $("shot-icon");
    icon.innerHTML = ICONS[kind];
    icon.dataset.kind = shot.kind || "";
    $("shot-name").textContent = shot.shot || shot.kind || "–";
    const mods = shot.modifiers || {};
    setBadge("framing", mods.framing || "normal", "normal");
    setBadge("angle", mods.angle || "standard", "standard");
    let mv = shot.movement || "";
    if (!mv || mv === "none") mv = (shot.kind === "orbit" || shot.kind === "truck") ? shot.kind : "static";
    setBadge("movement", mv, ["static", "track", "follow"]);
  }

  function setBadge(id, value, plain) {
    const el = $(id);
    el.textContent = String(value).toUpperCase();
    const plainList = Array.isArray(plain) ? plain : [plain];
    el.classList.toggle("hi", plainList.indexOf(value) < 0);
  }

  function setPointing(flags) {
    for (const side of ["left", "right"]) {
      const on = !!flags["point_" + side];
      const el = $("point-" + side);
      el.classList.toggle("on", on);
      el.classList.toggle("off", !on);
    }
  }

  // ------------------------------------------------------------------ tree
  function nodePath(node, parentPath) {
    if (node.path) return String(node.path);
    return parentPath ? parentPath + "/" + node.name : String(node.name);
  }

  function drawTree(tree) {
    const svg = $("tree");
    svg.innerHTML = "";
    $("tree-empty").hidden = !!tree;
    if (!tree) return;
    const rows = [];
    (function walk(node, depth, parentPath, parentRow) {
      const path = nodePath(node, parentPath);
      const row = rows.length;
      rows.push({ node, depth, path, parentRow });
      for (const child of node.children || []) walk(child, depth + 1, path, row);
    })(tree, 0, "", -1);
    const ROW = 23, INDENT = 18, PAD = 6;
    let width = 200;
    const g = document.createElementNS(SVGNS, "g");
    svg.appendChild(g);
    const edges = document.createElementNS(SVGNS, "g");
    g.appendChild(edges);
    rows.forEach((r, i) => {
      const x = PAD + r.depth * INDENT, y = PAD + i * ROW;
      if (r.parentRow >= 0) {
        const px = PAD + rows[r.parentRow].depth * INDENT + 8, py = PAD + r.parentRow * ROW + ROW - 6;
        const e = document.createElementNS(SVGNS, "path");
        e.setAttribute("d", `M${px} ${py} V${y + (ROW - 6) / 2} H${x}`);
        e.setAttribute("class", "edge");
        edges.appendChild(e);
      }
      const ng = document.createElementNS(SVGNS, "g");
      ng.setAttribute("class", "node");
      ng.dataset.path = r.path;
      ng.dataset.key = r.node.status_of ? String(r.node.status_of) : r.path; // whose status to show
      ng.dataset.name = r.node.name;
      ng.dataset.status = "INVALID";
      const label = String(r.node.label || r.node.name);
      let type = r.node.type ? String(r.node.type) : "";
      if (label.toLowerCase().startsWith(type.toLowerCase())) type = ""; // "sequence", "shot object" say it already
      const w = 16 + label.length * 7.2 + (type ? 10 + type.length * 6 : 0);
      const rect = document.createElementNS(SVGNS, "rect");
      rect.setAttribute("x", x); rect.setAttribute("y", y);
      rect.setAttribute("width", w); rect.setAttribute("height", ROW - 6);
      const title = document.createElementNS(SVGNS, "title");
      title.textContent = `${r.path}${type ? " (" + type + ")" : ""}`;
      const t1 = document.createElementNS(SVGNS, "text");
      t1.setAttribute("x", x + 8); t1.setAttribute("y", y + (ROW - 6) / 2 + 1);
      t1.textContent = label;
      const t2 = document.createElementNS(SVGNS, "text");
      t2.setAttribute("class", "type");
      t2.setAttribute("x", x + 14 + label.length * 7.2); t2.setAttribute("y", y + (ROW - 6) / 2 + 1);
      t2.textContent = type;
      ng.append(rect, title, t1, t2);
      g.appendChild(ng);
      width = Math.max(width, x + w + PAD);
    });
    svg.setAttribute("width", width);
    svg.setAttribute("height", PAD * 2 + rows.length * ROW);
    applyStatuses();
  }

  function applyStatuses() {
    for (const ng of $("tree").querySelectorAll("g.node")) {
      let s = st.statuses[ng.dataset.key];
      if (s === undefined) s = st.statuses[ng.dataset.path];
      ng.dataset.status = s || "INVALID";
    }
  }

  // ------------------------------------------------------------------ blackboard
  function fmt(v) {
    if (v === null || v === undefined) return "–";
    if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(3);
    if (Array.isArray(v)) return "[" + v.map(fmt).join(", ") + "]";
    if (typeof v === "object") return JSON.stringify(v);
    return String(v);
  }

  function drawBlackboard(changed) {
    const body = $("blackboard").tBodies[0];
    body.innerHTML = "";
    const keys = Object.keys(st.blackboard).sort();
    for (const k of keys) {
      const tr = body.insertRow();
      tr.dataset.key = k;
      if (changed && k in changed) tr.className = "changed";
      tr.insertCell().textContent = k;
      tr.insertCell().textContent = fmt(st.blackboard[k]);
    }
    if (!keys.length) {
      const tr = body.insertRow();
      const td = tr.insertCell();
      td.colSpan = 2; td.className = "muted"; td.textContent = "empty";
    }
  }

  // ------------------------------------------------------------------ recent cues strip
  function noteFlags(t, flags) {
    if (t === null || t === undefined) return;
    for (const name of Object.keys(CUE_COLORS)) {
      const on = !!flags[name];
      const iv = st.cueIntervals[name] || (st.cueIntervals[name] = []);
      if (on) {
        if (st.activeFlags[name] && iv.length) iv[iv.length - 1][1] = t;
        else iv.push([t, t]);
      }
      st.activeFlags[name] = on;
    }
  }

  function drawCues() {
    const cv = $("cue-strip");
    const dpr = window.devicePixelRatio || 1;
    const W = cv.clientWidth || 600, H = 120;
    if (cv.width !== W * dpr) { cv.width = W * dpr; cv.height = H * dpr; }
    const ctx = cv.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    const tNow = st.t === null ? 0 : st.t;
    const t0 = Math.max(0, tNow - CUE_WINDOW_S);
    const names = Object.keys(st.cueIntervals).filter((n) => st.cueIntervals[n].some((iv) => iv[1] >= t0));
    const LEFT = 110, lane = Math.min(18, (H - 18) / Math.max(names.length, 1));
    const x = (t) => LEFT + (W - LEFT - 8) * (t - t0) / CUE_WINDOW_S;
    ctx.font = "11px system-ui, sans-serif";
    ctx.strokeStyle = "#e2e5ea"; ctx.fillStyle = "#6b7280";
    for (let s = Math.ceil(t0 / 5) * 5; s <= tNow; s += 5) {
      ctx.beginPath(); ctx.moveTo(x(s), 0); ctx.lineTo(x(s), H - 14); ctx.stroke();
      ctx.fillText(s.toFixed(0) + " s", x(s) - 8, H - 3);
    }
    names.forEach((name, i) => {
      const y = 4 + i * lane;
      ctx.fillStyle = "#374151";
      ctx.fillText(name, 4, y + lane * 0.7);
      ctx.fillStyle = CUE_COLORS[name] || "#555";
      for (const [a, b] of st.cueIntervals[name]) {
        if (b < t0) continue;
        const xa = x(Math.max(a, t0));
        ctx.fillRect(xa, y + 2, Math.max(3, x(b) - xa), lane - 5);
      }
    });
    if (!names.length) { ctx.fillStyle = "#9ca3af"; ctx.fillText("no cues yet", LEFT, 40); }
    cv.dataset.cues = names.join(",");
  }

  // ------------------------------------------------------------------ camera frames
  function wantFrame(index) {
    st.frameWanted = Math.max(st.frameWanted, index);
    if (st.frameLoading || st.frameWanted <= st.frameShown) return;
    st.frameLoading = true;
    const target = st.frameWanted;
    const img = $("frame");
    img.onload = () => {
      st.frameLoading = false; st.frameShown = target;
      img.dataset.index = target;
      $("no-frame").hidden = true;
      wantFrame(st.frameWanted);
    };
    img.onerror = () => { st.frameLoading = false; };
    img.src = "/frame.jpg?i=" + target;
  }

  // the sensing camera (a camera take): the instructor as sensed, skeleton and hand landmarks drawn on
  function wantSensing(index) {
    st.sensingWanted = Math.max(st.sensingWanted || 0, index);
    if (st.sensingLoading || st.sensingWanted <= (st.sensingShown || 0)) return;
    st.sensingLoading = true;
    const target = st.sensingWanted;
    const img = $("sensing");
    img.onload = () => {
      st.sensingLoading = false; st.sensingShown = target;
      img.dataset.index = target;
      $("sensing-panel").hidden = false;
      wantSensing(st.sensingWanted);
    };
    img.onerror = () => { st.sensingLoading = false; };
    img.src = "/sensing.jpg?i=" + target;
  }

  // ------------------------------------------------------------------ events
  function logEvent(text, t) {
    const li = document.createElement("li");
    const b = document.createElement("b");
    b.textContent = t === null || t === undefined ? "" : Number(t).toFixed(2) + " s";
    li.append(b, document.createTextNode(" " + text));
    const ul = $("events");
    ul.prepend(li);
    while (ul.children.length > 100) ul.lastChild.remove();
  }

  function setPaused(p) {
    st.paused = !!p;
    $("paused").hidden = !st.paused;
    const b = $("btn-pause");
    b.textContent = st.paused ? "Resume" : "Pause";
    b.classList.toggle("active", st.paused);
  }

  function setClock(t) {
    if (t === null || t === undefined) return;
    st.t = Math.max(st.t === null ? t : st.t, t);
    $("clock").textContent = "t = " + Number(st.t).toFixed(2) + " s";
  }

  function applyState(s) {
    st.statuses = s.statuses || {};
    st.blackboard = s.blackboard || {};
    st.tree = s.tree;
    drawTree(s.tree);
    drawBlackboard();
    if (s.shot) setShot(s.shot);
    setPointing(s.flags || {});
    setPaused(s.paused);
    setClock(s.tick_t);
    const sel = $("inject-cue");
    if (!sel.options.length) {
      for (const name of s.cue_names || []) sel.add(new Option(name, name));
      if ((s.cue_names || []).indexOf("point_right") >= 0) sel.value = "point_right";
    }
    for (const c of s.cue_log || []) {
      const iv = st.cueIntervals[c.cue] || (st.cueIntervals[c.cue] = []);
      iv.push([c.t, c.t]);
    }
    for (const e of s.events || []) logEvent(`${e.kind}: ${e.message}`, e.t);
    if (s.frame_index) wantFrame(s.frame_index);
    if (s.sensing_index) wantSensing(s.sensing_index);
    drawCues();
  }

  function connect() {
    const es = new EventSource("/events");
    const on = (kind, fn) => es.addEventListener(kind, (ev) => fn(JSON.parse(ev.data)));
    es.onopen = () => { $("conn").className = "conn on"; $("conn").textContent = "live"; };
    es.onerror = () => { $("conn").className = "conn off"; $("conn").textContent = "reconnecting…"; };
    on("hello", (d) => applyState(d.state));
    on("tree", (tree) => { st.tree = tree; st.statuses = {}; drawTree(tree); logEvent("tree loaded: " + tree.name, st.t); });
    on("tick", (d) => {
      st.ticks += 1;
      st.statuses = d.statuses || {};
      applyStatuses();
      const ch = d.blackboard_changes || {};
      if (Object.keys(ch).length) { Object.assign(st.blackboard, ch); drawBlackboard(ch); }
      setClock(d.t);
      document.body.dataset.ticks = st.ticks;
    });
    on("shot", (d) => { setShot(d); logEvent(`shot ${d.shot} (${d.kind})` + (d.cue ? ` on ${d.cue}` : ""), d.t); });
    on("cues", (d) => { setPointing(d.flags || {}); noteFlags(d.t, d.flags || {}); setClock(d.t); });
    on("frame", (d) => wantFrame(d.index));
    on("sensing", (d) => wantSensing(d.index));
    on("event", (d) => logEvent(`${d.kind}: ${d.message}`, d.t));
    on("control", (d) => { setPaused(d.paused); });
    on("bye", () => { es.close(); $("conn").className = "conn off"; $("conn").textContent = "session ended"; });
  }

  // ------------------------------------------------------------------ controls
  async function send(body) {
    const status = $("control-status");
    try {
      const r = await fetch("/control", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
      const j = await r.json();
      if (!r.ok || !j.ok) throw new Error(j.error || r.statusText);
      const c = j.control;
      status.className = "control-status";
      status.textContent = "sent: " + c.kind + (c.kind === "inject" ? ` ${c.cue} for ${c.duration} s` : "") + (c.kind === "step" ? ` ${c.n} tick` : "");
      if (c.kind === "pause" || c.kind === "step") setPaused(true);
      if (c.kind === "resume") setPaused(false);
    } catch (err) {
      status.className = "control-status error";
      status.textContent = "not sent: " + err.message;
    }
  }

  $("btn-pause").onclick = () => send({ kind: st.paused ? "resume" : "pause" });
  $("btn-step").onclick = () => send({ kind: "step", n: 1 });
  $("btn-inject").onclick = () => send({ kind: "inject", cue: $("inject-cue").value, duration: parseFloat($("inject-duration").value) });
  $("btn-reload").onclick = () => send({ kind: "reload" });
  document.addEventListener("keydown", (ev) => {
    if (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT") return;
    if (ev.key === " ") { ev.preventDefault(); $("btn-pause").click(); }
    if (ev.key === "s") $("btn-step").click();
  });

  // ?view=camera: only the camera preview and its widgets, full window (the display that faces
  // the instructor, paper sec. 4.3); the default view is the producer's, with tree and controls
  if (new URLSearchParams(location.search).get("view") === "camera") document.body.classList.add("camera-only");

  $("cue-window").textContent = CUE_WINDOW_S;
  setInterval(drawCues, 500);
  connect();
})();
