// esm simulate: the page. Plain JavaScript, no build step. It draws a "view" of the session
// (esm/simulate/session.py: Session.view) and sends the user's choices back. Two backends give
// views: the server (every action is a POST to /api/…, with the session's token), or, in a file
// written by --html, a LocalSession over the product embedded in the page.

const DATA = JSON.parse(document.getElementById("esm-data").textContent);
// The token of the printed URL opens the page; the server's answer set it as a cookie (HttpOnly,
// SameSite=Strict), which every later request carries. It is taken out of the address bar, so
// that it is in no bookmark or screenshot; a reload of the page goes by the cookie.
const TOKEN = new URLSearchParams(location.search).get("token") || "";
if (TOKEN && DATA.mode === "server") history.replaceState(null, "", location.pathname);
const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------- backends

class ServerBackend {
  headers(extra = {}) {
    return TOKEN ? Object.assign({ "X-Esm-Token": TOKEN }, extra) : extra;
  }
  async call(action, body = {}) {
    const response = await fetch(`/api/${action}`, {
      method: "POST", headers: this.headers({ "Content-Type": "application/json" }), body: JSON.stringify(body),
    });
    return await this.answer(response);
  }
  // The server's JSON, or its refusal as { error } (a 403 after the server was restarted, say).
  async answer(response) {
    let data;
    try { data = await response.json(); } catch (e) { data = { error: `the server answered ${response.status}` }; }
    if (!response.ok) throw data;
    return data;
  }
  exportTrace() {
    download("/api/trace");  // a link, not a fetch: the browser writes the streamed file as it comes
  }
  async walk() {
    return await this.answer(await fetch("/api/walk", { headers: this.headers() }));
  }
}

// The same session semantics as esm/simulate/session.py, over the embedded reachable product:
// states are numbered (0 is the initial state); each has its successors as [step, state] pairs.
class LocalSession {
  constructor(model) {
    this.m = model;
    this.reset();
  }
  reset() { this.steps = []; this.cursor = 0; this.loaded = false; }
  load(history) { this.steps = history.map((h) => h.slice()); this.cursor = 0; this.loaded = history.length > 0; }
  get fromTrace() {
    const h = this.m.history;
    return this.loaded && this.steps.length === h.length && this.steps.every((s, i) => s[0] === h[i][0] && s[1] === h[i][1]);
  }
  stateAt(i) { return i === 0 ? 0 : this.steps[i - 1][1]; }
  get state() { return this.stateAt(this.cursor); }
  async call(action, body = {}) {
    if (action === "step") this.take(body.index);
    else if (action === "goto") this.cursor = Math.max(0, Math.min(body.to, this.steps.length));
    else if (action === "back") this.cursor = Math.max(0, this.cursor - 1);
    else if (action === "forward") this.forward();
    else if (action === "reset") this.reset();
    else if (action === "random") this.random(body.count);
    else throw { error: `not available in a saved page: ${action}`, view: this.view() };
    return this.view();
  }
  take(index) {
    const next = this.m.states[this.state].n[index];
    if (!next) throw { error: `no enabled step ${index}`, view: this.view() };
    if (next[1] < 0) throw { error: `this step cannot be taken: ${next[2]}`, view: this.view() };
    const ahead = this.steps[this.cursor];
    if (!(ahead && ahead[0] === next[0] && ahead[1] === next[1])) {
      this.steps.length = this.cursor;
      this.steps.push([next[0], next[1]]);
    }
    this.cursor += 1;
  }
  forward() {
    const loop = this.fromTrace ? this.m.loop_start : null;
    if (this.cursor < this.steps.length) this.cursor += 1;
    else if (loop !== null && loop < this.steps.length) this.cursor = loop + 1;
  }
  random(count) {
    for (let k = 0; k < count; k++) {
      const ok = this.m.states[this.state].n.map((n, i) => [n, i]).filter(([n]) => n[1] >= 0);
      if (!ok.length) return;
      this.take(ok[Math.floor(Math.random() * ok.length)][1]);
    }
  }
  elapsed() {
    // As Session.elapsed: the ticks of the history up to the cursor, and in seconds.
    const m = this.m;
    const ticks = this.steps.slice(0, this.cursor)  // a trace's folded run of ticks counts its ticks
      .reduce((n, [id]) => n + (m.steps[id].view.kind === "tick" ? (m.steps[id].trace.ticks || 1) : 0), 0);
    return { ticks, seconds: m.timeunit === null ? null : ticks * m.timeunit };
  }
  view() {
    const m = this.m, here = m.states[this.state];
    const before = this.cursor > 0 ? m.states[this.stateAt(this.cursor - 1)] : null;
    const step = (id, extra) => Object.assign({}, m.steps[id].view, extra);
    return {
      system: m.system,
      cursor: this.cursor,
      activities: Object.fromEntries(m.machines.map((name, i) => [name, here.v[m.activity_vars[i]]])),
      activity_codes: here.a.map((code, i) => [i, code]),
      variables: m.variables.map((v, k) => Object.assign({}, v, {
        value: here.v[k], changed: before !== null && before.v[k] !== here.v[k] })),
      last: this.cursor > 0 ? step(this.steps[this.cursor - 1][0]) : null,
      enabled: here.n.map((n, i) => step(n[0], { index: i, fault: n[1] < 0 ? n[2] : null })),
      deadlock: here.n.length === 0 && !here.e,
      end: here.n.length === 0 && !!here.e,
      time: m.timed ? this.elapsed() : null,
      invariants: m.invariants.map((p, k) => Object.assign({}, p, { holds: !here.bad.includes(k) })),
      length: this.steps.length,
      history: this.steps.map(([id], i) => step(id, { index: i + 1 })),
      loop_start: this.fromTrace ? m.loop_start : null,
      violation: this.fromTrace ? m.violation : null, verdict: this.fromTrace ? m.verdict : null,
      from_trace: this.fromTrace,
    };
  }
  exportTrace() {
    download(URL.createObjectURL(new Blob([this.traceText()], { type: "application/json" })));
  }
  traceText() {
    // The esm-trace/1 form of esm/check/trace.py (Trace.to_dict), built from the embedded states.
    const m = this.m, decoded = (id) => Object.fromEntries(m.trace_vars.map((n, k) => [n, m.states[id].d[k]]));
    const out = [];
    let previous = decoded(0);
    this.steps.slice(0, this.cursor).forEach(([id, state], i) => {
      const now = decoded(state);
      const changed = Object.fromEntries(Object.keys(now).filter((k) => now[k] !== previous[k]).map((k) => [k, now[k]]));
      out.push(Object.assign({ index: i + 1 }, m.steps[id].trace, { changed, state: now }));
      previous = now;
    });
    const here = m.states[this.state];
    const faults = here.n.filter((n) => n[1] < 0);
    const violation = here.bad.length ? { kind: "invariant", property: m.invariants[here.bad[0]].name }
      : faults.length ? { kind: "runtime", message: faults[0][2], step: m.steps[faults[0][0]].trace.actions.map((a) => a.text) }
      : here.n.length === 0 && !here.e ? { kind: "deadlock" } : null;
    return JSON.stringify({ format: "esm-trace/1", system: m.system, variables: m.trace_vars,
      initial: decoded(0), steps: out, loop_start: null, violation }, null, 2) + "\n";
  }
}

const backend = DATA.mode === "server" ? new ServerBackend() : new LocalSession(DATA.model);
if (DATA.mode !== "server") backend.load(DATA.model.history);

// ---------------------------------------------------------------- drawing a view

let current = null;

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v; else if (k === "text") node.textContent = v; else node.setAttribute(k, v);
  }
  for (const child of children) node.append(child);
  return node;
}

// Save the history's trace file from `href`, named after the system.
function download(href) {
  const link = el("a", { href, download: `${current.system}-trace.json` });
  document.body.append(link); link.click(); link.remove();
}

function stepText(step) {
  const values = step.values.length ? `  (value${step.values.length > 1 ? "s" : ""} ${step.values.join(", ")})` : "";
  return `${step.label}${values}${step.moves ? `   (${step.moves})` : ""}`;
}

// The moving machines before a step, as the trace table's column has them (none for a loss).
function machinesText(step) {
  return step.machines.length ? `${step.machines.join(", ")}: ` : "";
}

function drawDiagram(view) {
  const svg = $("diagram").querySelector("svg");
  if (!svg) return;
  svg.querySelectorAll(".current, .last").forEach((g) => g.classList.remove("current", "last"));
  for (const [machine, code] of view.activity_codes) {
    const node = svg.querySelector(`[data-activity="${machine}:${code}"]`);
    if (node) node.classList.add("current");
  }
  if (view.last) {
    for (const [machine, action] of view.last.edges) {
      svg.querySelectorAll("[data-actions]").forEach((g) => {
        if (g.dataset.actions.split(" ").includes(`${machine}:${action}`)) g.classList.add("last");
      });
    }
    if (view.last.channel) {
      svg.querySelectorAll("[data-channel]").forEach((g) => {
        if (g.dataset.channel === view.last.channel) g.classList.add("last");
      });
    }
  }
}

function drawEnabled(view) {
  const box = $("enabled");
  box.replaceChildren();
  view.enabled.forEach((step) => {
    const button = el("button", { class: step.fault ? "fault" : "step", "data-index": String(step.index),
      "aria-disabled": step.fault ? "true" : "false",
      title: step.fault ? `run-time error: ${step.fault}` : `take this step (${step.kind})` },
      el("span", { class: "machines", text: machinesText(step) }), stepText(step));
    if (step.fault) button.append(el("div", { class: "fault-text", text: `✗ ${step.fault}` }));
    else button.addEventListener("click", () => act("step", { index: step.index }));
    box.append(button);
  });
  if (view.deadlock) box.append(el("div", { class: "none", text: "deadlock: no step is enabled" }));
  if (view.end) box.append(el("div", { class: "none", text: "valid end: no step is enabled, and the state satisfies an `end` declaration" }));
}

// The time at the cursor of a timed spec: its ticks, and in ms or s when the spec has a `timeunit`.
function timeText(time) {
  const ticks = `time: ${time.ticks} tick${time.ticks === 1 ? "" : "s"}`;
  if (time.seconds === null) return ticks;
  const s = time.seconds;
  return `${ticks} = ${s < 1 && s !== 0 ? `${+(s * 1000).toPrecision(12)} ms` : `${+s.toPrecision(12)} s`}`;
}

function drawVariables(view) {
  const body = $("variables").querySelector("tbody");
  body.replaceChildren(...view.variables.map((v) => el("tr",
    { class: v.changed ? "changed" : "", "data-name": v.name, "data-kind": v.kind },
    el("td", { class: "name", text: v.name }), el("td", { class: "value", text: v.value }))));
}

function drawInvariants(view) {
  const list = $("invariants");
  list.replaceChildren(...view.invariants.map((p) => el("li",
    { class: p.holds ? "holds" : "fails", "data-name": p.name },
    `${p.holds ? "✓" : "✗"} ${p.name}: ${p.holds ? "holds" : "FAILS"} here   `, el("code", { text: p.text }))));
  if (!view.invariants.length) list.append(el("li", { text: "(the spec declares no invariant)" }));
}

function drawHistory(view) {
  // view.history may be a window of a long history: each step carries its own index.
  const list = $("history");
  const items = [];
  const first = view.history.length ? view.history[0].index : view.length + 1;
  if (first === 1 || view.length === 0) items.push([0, el("li", { text: "(initial)" })]);
  else items.push([null, el("li", { class: "cycle-note", text: `… steps 1–${first - 1} (go back to see them)` })]);
  view.history.forEach((step) => items.push([step.index, el("li", {},
    `${machinesText(step)}${stepText(step)}`)]));
  const last = view.history.length ? view.history[view.history.length - 1].index : 0;
  if (last < view.length) items.push([null, el("li", { class: "cycle-note", text: `… steps ${last + 1}–${view.length}` })]);
  for (const [i, item] of items) {
    if (i === null) continue;
    item.dataset.to = String(i);
    item.value = i;
    if (i === view.cursor) item.classList.add("current");
    if (i > view.cursor) item.classList.add("future");
    if (view.loop_start !== null && i === view.loop_start + 1) item.classList.add("cycle-start");
    if (view.verdict && i === view.verdict.step) item.classList.add(view.verdict.counterexample ? "violation" : "witness");
    item.addEventListener("click", () => act("goto", { to: i }));
  }
  if (view.loop_start !== null) {
    const n = view.length;
    items.push([null, el("li", { class: "cycle-note", text: view.loop_start === n
      ? `↺ the state of step ${n} repeats forever (${view.violation && view.violation.end ? "a valid end state" : "a deadlock"}: stuttering)`
      : `↺ back to the state of step ${view.loop_start}: the cycle (steps ${view.loop_start + 1}–${n}) repeats forever; Forward goes round it` })]);
  }
  list.replaceChildren(...items.map(([, item]) => item));
  const here = list.querySelector("li.current");
  if (here && here.scrollIntoView) here.scrollIntoView({ block: "nearest" });
}

function drawStatus(view) {
  const status = $("status");
  const parts = [];
  const failing = view.invariants.filter((p) => !p.holds).map((p) => p.name);
  parts.push(`state ${view.cursor} of ${view.length}`);
  if (failing.length) parts.push(el("span", { class: "bad", text: `invariant violated: ${failing.join(", ")}` }));
  const faults = view.enabled.filter((s) => s.fault);
  if (faults.length) parts.push(el("span", { class: "bad", text: `run-time error: ${faults[0].fault}` }));
  if (view.deadlock) parts.push(el("span", { class: "bad", text: "deadlock" }));
  if (view.end) parts.push(el("span", { class: "end", text: "valid end" }));
  if (view.time) parts.push(el("span", { class: "time", text: timeText(view.time) }));
  if (view.verdict) {  // worded by esm/simulate/verdict.py, for every kind of trace esm writes
    parts.push(el("span", { class: view.verdict.counterexample ? "bad" : "good", id: "counterexample",
      text: view.verdict.text }));
  }
  status.replaceChildren(...parts.flatMap((p, i) => (i ? [" · ", p] : [p])));
}

function draw(view) {
  current = view;
  $("title").textContent = `esm simulate — system ${view.system}${DATA.spec ? ` (${DATA.spec})` : ""}`;
  drawDiagram(view);
  drawEnabled(view);
  drawVariables(view);
  drawInvariants(view);
  drawHistory(view);
  drawStatus(view);
  $("back").disabled = view.cursor === 0;
  $("forward").disabled = view.cursor === view.length && view.loop_start === null;
  document.body.dataset.cursor = String(view.cursor);
  if (DATA.gait) figure.show(view);
}

function showMessage(text) {
  const box = $("message");
  box.textContent = text || "";
  box.hidden = !text;
}

async function act(action, body = {}) {
  const start = performance.now();
  try {
    showMessage("");
    draw(await backend.call(action, Object.assign({ cursor: current.cursor }, body)));
    // How long the answer and the redraw took (bench/bench_simulate.py reads it).
    document.body.dataset.responseMs = (performance.now() - start).toFixed(2);
  } catch (failure) {
    showMessage(failure.error || String(failure));
    if (failure.view) draw(failure.view);
  }
}

// ---------------------------------------------------------------- the stick figure (--gait)

// The server plans the walk of the history (esm.motion.walk: Girard's timing, inverse kinematics)
// and sends the poses; the canvas plays the frames from the previous step's instant to this one's.
// Planning takes a while (inverse kinematics per frame), so the clicks made meanwhile are folded
// into one more request once the one in flight has come back.
const figure = {
  walk: null, shownTime: 0, timer: null, busy: false, wanted: null,
  async show(view) {
    $("figure").hidden = false;
    this.wanted = view;
    if (this.busy) return;
    this.busy = true;
    try {
      while (this.wanted !== null) {
        const target = this.wanted;
        this.wanted = null;
        this.walk = await backend.walk();
        if (this.wanted === null) this.playTo(target);
      }
    } catch (failure) {
      showMessage(failure.error || String(failure));
    } finally {
      this.busy = false;
    }
  },
  playTo(view) {
    const times = this.walk.step_times;
    const target = view.cursor === 0 ? 0 : times[view.cursor - 1];
    this.play(Math.min(this.shownTime, target), target);
  },
  play(from, to) {
    clearInterval(this.timer);
    const frames = this.walk.times;
    let t = from;
    const tick = () => {
      this.draw(t);
      this.shownTime = t;
      if (t >= to) { clearInterval(this.timer); return; }
      t = Math.min(to, t + 1 / 20);
    };
    tick();
    if (frames.length) this.timer = setInterval(tick, 1000 / 20);
  },
  frameAt(t) {
    const times = this.walk.times;
    let i = 0;
    while (i + 1 < times.length && times[i + 1] <= t + 1e-9) i++;
    return i;
  },
  draw(t) {
    const w = this.walk, canvas = $("figure"), ctx = canvas.getContext("2d");
    const f = this.frameAt(t);
    // The view follows the body (as a camera would), at a scale fixed by the figure's height.
    const [, y0, , y1] = w.extent;
    const scale = (canvas.height - 30) / (y1 - y0);
    const body = w.body[f], centre = body.reduce((sum, p) => sum + p[0], 0) / body.length;
    const x0 = centre - canvas.width / scale / 2;
    const px = (p) => [(p[0] - x0) * scale, canvas.height - 20 - (p[1] - y0) * scale];
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    const ground = px([0, 0])[1];
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(0, ground); ctx.lineTo(canvas.width, ground);
    for (let x = Math.ceil(x0 / w.ground_step) * w.ground_step; x < x0 + canvas.width / scale; x += w.ground_step) {
      ctx.moveTo(px([x, 0])[0], ground); ctx.lineTo(px([x, 0])[0] - 6, ground + 8);
    }
    ctx.stroke();
    const bad = w.violated[f];
    w.legs.forEach((leg, k) => {
      ctx.strokeStyle = bad ? "#b00020" : w.far[k] ? "#9fb4dc" : "#1f5fd6";
      ctx.lineWidth = w.airborne[k][f] ? 4 : 3;
      ctx.beginPath();
      leg[f].forEach((p, j) => { const [x, y] = px(p); if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      ctx.stroke();
    });
    ctx.fillStyle = bad ? "#f4a6a6" : "#c8d6f0"; ctx.strokeStyle = "#333"; ctx.lineWidth = 1.5;
    ctx.beginPath();
    w.body[f].forEach((p, j) => { const [x, y] = px(p); if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.closePath(); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#222"; ctx.font = "13px Helvetica";
    ctx.fillText(`t = ${t.toFixed(2)} s   ${w.captions[f] || ""}`, 8, 16);
    canvas.dataset.time = t.toFixed(3);
    canvas.dataset.frame = String(f);
  },
};

// ---------------------------------------------------------------- wiring

$("back").addEventListener("click", () => act("back"));
$("forward").addEventListener("click", () => act("forward"));
$("reset").addEventListener("click", () => act("reset"));
$("random").addEventListener("click", () => act("random", { count: Number($("random-count").value) }));
$("reload").addEventListener("click", async () => {
  try {
    const data = await backend.call("reload", {});
    showMessage(data.note || "");
    if (data.svg !== undefined) setDiagram(data.svg);
    if (data.spec) DATA.spec = data.spec;
    figure.shownTime = 0;
    draw(data.view);
  } catch (failure) {
    showMessage(failure.error || String(failure));
  }
});
$("export").addEventListener("click", () => backend.exportTrace());
if (DATA.mode === "server") {
  $("load").addEventListener("change", async (event) => {
    const file = event.target.files[0];
    if (!file) return;
    if (file.size > DATA.max_body) {
      showMessage(`${file.name}: ${file.size.toLocaleString("en")} bytes, more than the ${DATA.max_body.toLocaleString("en")} `
        + "a trace loaded in the page may have; start esm simulate with --trace instead");
      event.target.value = "";
      return;
    }
    await act("load", { text: await file.text(), name: file.name });
    event.target.value = "";
  });
} else {
  $("load-label").hidden = true;
}
$("reload").hidden = !DATA.reload;
document.addEventListener("keydown", (event) => {
  if (event.target.tagName === "INPUT") return;
  if (event.key === "ArrowLeft") act("back");
  if (event.key === "ArrowRight") act("forward");
});

function setDiagram(svg) {
  if (svg) $("diagram").innerHTML = svg;
  else $("diagram").textContent = "(no diagram: Graphviz's `dot` is not installed)";
}
setDiagram(DATA.svg);
if (DATA.error) showMessage(DATA.error);
draw(DATA.view);
