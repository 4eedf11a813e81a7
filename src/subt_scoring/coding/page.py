"""The coding page: one self-contained HTML document (no external assets: no network).

It shows the camera image the node holds (tags outlined), a button per object class
in the class's colour (keys 1-9 select them too), pause/resume of the bag, stepping
through the frames held while paused (so a coder can go back to the frame where an
artifact is best seen), undo of the last artifact line, the fiducials' best
sightings and the coded lines. A click on the image codes the selected class at that
pixel of the frame shown; a refusal (no depth there, no class selected, ...) is shown
as the server's message.

The input streams are listed under the image (`streams`): topic, type, messages decoded,
those dropped unread when the machine could not keep up, and in red why a stream cannot
be used (an unknown format, a PNG that does not decode, depth of the wrong size), as the
node's log says it once.

The elements a test drives have ids: `image` (data-seq, data-stamp), `class-<label>`,
`pause`, `resume`, `prev`, `next`, `live`, `undo`, `message`, `frame-stamp`,
`frame-depth`, `coded`, `streams`. Frames without a depth image (depth may come more
rarely than images) can be looked at but not coded.

The page's requests carry the session's token as the cookie the server set when the
page was opened from the printed URL (server.py); a refusal (403) is shown as it comes.
"""

PAGE_HTML = r"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>subt_scoring coding</title>
<style>
  body { font-family: sans-serif; margin: 0; background: #20232a; color: #e8e8e8; }
  header { padding: 6px 12px; background: #111; display: flex; gap: 16px; align-items: center; }
  header h1 { font-size: 16px; margin: 0; }
  main { display: flex; gap: 12px; padding: 10px; }
  #view { position: relative; flex: none; }
  .mark { position: absolute; width: 14px; height: 14px; margin: -9px 0 0 -9px;
          border: 2px solid #fff; border-radius: 50%; pointer-events: none; }
  .mark span { position: absolute; left: 16px; top: -4px; font-size: 11px; white-space: nowrap;
               text-shadow: 0 0 2px #000; pointer-events: none; }
  #image { display: block; max-width: 1024px; cursor: crosshair; background: #000;
           min-width: 320px; min-height: 240px; }
  #panel { flex: 1; min-width: 300px; font-size: 13px; }
  button { margin: 2px; padding: 5px 9px; border: 2px solid #555; border-radius: 4px;
           background: #3a3f4b; color: #fff; cursor: pointer; font-size: 13px; }
  button.cls { color: #000; font-weight: bold; }
  button.cls.selected { outline: 3px solid #fff; border-color: #fff; }
  #message { min-height: 1.4em; padding: 4px 6px; margin: 6px 0; border-radius: 3px; }
  #message.error { background: #7a1f1f; }
  #message.ok { background: #1f5a2a; }
  table { border-collapse: collapse; width: 100%; }
  td, th { border-bottom: 1px solid #444; padding: 2px 4px; text-align: left; }
  .mono { font-family: monospace; font-size: 12px; }
  #streams { font-size: 12px; margin: 6px 0; max-width: 1024px; overflow-wrap: anywhere; }
  #streams .bad { color: #ff8080; font-weight: bold; }
</style>
</head>
<body>
<header>
  <h1>subt_scoring: code artifacts</h1>
  <span>frame <span id="frame-seq">-</span> at <span id="frame-stamp" class="mono">-</span> s
    (<span id="frame-depth">-</span>)</span>
  <span id="playback">-</span>
  <span>output <span id="output" class="mono">-</span></span>
</header>
<main>
  <div id="view">
    <img id="image" alt="waiting for the first camera frame" data-seq="" data-stamp="">
    <div id="streams"></div>
  </div>
  <div id="panel">
    <div id="classes"></div>
    <div>
      <button id="pause">Pause</button><button id="resume">Play</button>
      <button id="prev" title="previous held frame (,)">&#9664; frame</button>
      <button id="next" title="next held frame (.)">frame &#9654;</button>
      <button id="live" title="follow the newest frame">live</button>
      <button id="undo" title="remove the last artifact line (u)">Undo last</button>
    </div>
    <div id="message"></div>
    <h3>Fiducials (best sighting)</h3>
    <table id="fiducials"><tr><th>tag</th><th>margin</th><th>time</th></tr></table>
    <h3>Coded artifacts</h3>
    <table id="coded"><tr><th>label</th><th>time</th><th>u v</th><th>report frame point</th></tr></table>
  </div>
</main>
<script>
"use strict";
var state = null;       // the last /state answer
var shownSeq = null;    // the frame on screen
var follow = true;      // show the newest frame as it arrives
var classesDrawn = "";

function $(id) { return document.getElementById(id); }

function say(text, ok) {
  var m = $("message");
  m.textContent = text;
  m.className = ok ? "ok" : "error";
}

function post(path, body) {
  return fetch(path, {method: "POST", headers: {"Content-Type": "application/json"},
                      body: JSON.stringify(body || {})})
    .then(function (r) {
      return r.json().then(function (j) {
        if (!r.ok) { throw new Error(j.error || ("HTTP " + r.status)); }
        return j;
      });
    });
}

function act(path, body, okText) {
  return post(path, body).then(function (j) {
    say(okText ? okText(j) : (j.message || "ok"), true);
    refresh();
    return j;
  }).catch(function (e) { say(e.message, false); });
}

function drawClasses() {
  var key = JSON.stringify(state.classes);
  if (key === classesDrawn) { return; }
  classesDrawn = key;
  var box = $("classes");
  box.innerHTML = "";
  state.classes.forEach(function (c, i) {
    var b = document.createElement("button");
    b.className = "cls";
    b.id = "class-" + c.label;
    b.textContent = (i < 9 ? (i + 1) + " " : "") + c.label;
    b.style.background = "rgb(" + c.rgb.join(",") + ")";
    b.onclick = function () { act("/select", {label: c.label}, function () { return "class " + c.label; }); };
    box.appendChild(b);
  });
}

function showFrame(seq) {
  var img = $("image");
  if (seq === null || String(seq) === img.dataset.seq) { return; }
  var held = state.frames.held;
  var f = held.filter(function (h) { return h.seq === seq; })[0];
  if (!f) { return; }
  var next = new Image();
  next.onload = function () {
    img.src = next.src;
    img.dataset.seq = String(f.seq);
    img.dataset.stamp = f.time;
    img.dataset.width = String(f.width);
    img.dataset.height = String(f.height);
    $("frame-seq").textContent = f.seq;
    $("frame-stamp").textContent = f.time;
    $("frame-depth").textContent = f.depth ? "depth" : "no depth";
    drawMarks();
  };
  next.src = "/image.jpg?seq=" + f.seq;
  shownSeq = seq;
}

// Circles where artifacts were coded on the frame shown (same stamp).
function drawMarks() {
  var img = $("image"), view = $("view");
  Array.prototype.slice.call(view.querySelectorAll(".mark")).forEach(function (m) { m.remove(); });
  if (!state || !img.dataset.seq) { return; }
  var sx = img.clientWidth / Number(img.dataset.width), sy = img.clientHeight / Number(img.dataset.height);
  var colours = {};
  state.classes.forEach(function (c) { colours[c.label] = "rgb(" + c.rgb.join(",") + ")"; });
  state.artifacts.forEach(function (a) {
    if (a.time !== img.dataset.stamp) { return; }
    var m = document.createElement("div");
    m.className = "mark";
    m.style.left = (img.offsetLeft + (a.u + 0.5) * sx) + "px";
    m.style.top = (img.offsetTop + (a.v + 0.5) * sy) + "px";
    m.style.borderColor = colours[a.label] || "#fff";
    var t = document.createElement("span");
    t.textContent = a.label;
    t.style.color = colours[a.label] || "#fff";
    m.appendChild(t);
    view.appendChild(m);
  });
}

function render() {
  drawClasses();
  state.classes.forEach(function (c) {
    var b = $("class-" + c.label);
    if (b) { b.classList.toggle("selected", c.label === state.selected); }
  });
  $("playback").textContent = state.paused ? "paused" : "playing";
  $("output").textContent = state.output + (state.written ? "" : " (not written yet)");
  var held = state.frames.held;
  if (held.length) {
    var seqs = held.map(function (h) { return h.seq; });
    if (follow || seqs.indexOf(shownSeq) < 0) { showFrame(seqs[seqs.length - 1]); }
  }
  var ft = $("fiducials");
  ft.innerHTML = "<tr><th>tag</th><th>margin</th><th>time</th></tr>";
  state.fiducials.forEach(function (f) {
    var r = ft.insertRow();
    r.insertCell().textContent = f.tag_id;
    r.insertCell().textContent = f.margin.toFixed(1);
    r.insertCell().textContent = f.time;
  });
  var ct = $("coded");
  ct.innerHTML = "<tr><th>label</th><th>time</th><th>u v</th><th>report frame point</th></tr>";
  state.artifacts.forEach(function (a) {
    var r = ct.insertRow();
    r.insertCell().textContent = a.label;
    r.insertCell().textContent = a.time;
    r.insertCell().textContent = a.u + " " + a.v;
    r.insertCell().textContent = a.point_report.map(function (x) { return x.toFixed(2); }).join(" ");
  });
  drawStreams();
  drawMarks();
}

function drawStreams() {
  var box = $("streams");
  box.innerHTML = "";
  (state.streams || []).forEach(function (s) {
    var line = document.createElement("div");
    line.className = "stream" + (s.error ? " bad" : "");
    line.dataset.role = s.role;
    line.textContent = s.role + " " + s.topic + " (" + s.type + "): " + s.decoded + " decoded" +
      (s.refused ? ", " + s.refused + " refused" : "") +
      (s.dropped ? ", " + s.dropped + " dropped (this machine could not keep up: play slower)" : "") +
      (s.error ? ": " + s.error : "");
    box.appendChild(line);
  });
}

function refresh() {
  return fetch("/state").then(function (r) {
    return r.json().then(function (j) {
      if (!r.ok) { throw new Error("refused: " + (j.error || ("HTTP " + r.status))); }
      return j;
    });
  }).then(function (j) {
    state = j;
    render();
  }).catch(function (e) {
    $("playback").textContent = e.message.indexOf("refused") === 0 ? e.message : "node not answering";
  });
}

function step(delta) {
  if (!state || !state.frames.held.length) { return; }
  var seqs = state.frames.held.map(function (h) { return h.seq; });
  var i = seqs.indexOf(shownSeq);
  if (i < 0) { i = seqs.length - 1; }
  i = Math.max(0, Math.min(seqs.length - 1, i + delta));
  follow = false;
  showFrame(seqs[i]);
}

$("image").addEventListener("click", function (ev) {
  var img = $("image");
  if (!img.dataset.seq) { say("no frame yet", false); return; }
  var rect = img.getBoundingClientRect();
  var w = Number(img.dataset.width), h = Number(img.dataset.height);
  var u = Math.floor((ev.clientX - rect.left) * w / rect.width);
  var v = Math.floor((ev.clientY - rect.top) * h / rect.height);
  act("/click", {u: u, v: v, seq: Number(img.dataset.seq)}, function (j) {
    return "coded " + j.report.label + " at " + u + " " + v + ": " + j.report.line;
  });
});
$("pause").onclick = function () { act("/pause", {}); };
$("resume").onclick = function () { follow = true; act("/resume", {}); };
$("prev").onclick = function () { step(-1); };
$("next").onclick = function () { step(1); };
$("live").onclick = function () { follow = true; refresh(); };
$("undo").onclick = function () {
  act("/undo", {}, function (j) { return "removed " + j.removed.line; });
};
document.addEventListener("keydown", function (ev) {
  if (!state) { return; }
  var n = Number(ev.key);
  if (n >= 1 && n <= 9 && n <= state.classes.length) {
    var c = state.classes[n - 1].label;
    act("/select", {label: c}, function () { return "class " + c; });
  } else if (ev.key === " ") {
    ev.preventDefault();
    act(state.paused ? "/resume" : "/pause", {});
  } else if (ev.key === ",") { step(-1); }
  else if (ev.key === ".") { step(1); }
  else if (ev.key === "u") { $("undo").onclick(); }
});
refresh();
setInterval(refresh, 250);
</script>
</body>
</html>
"""
