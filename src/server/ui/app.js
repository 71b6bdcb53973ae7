// gta1 playground: a screenshot in, instructions typed one after another, each answer a numbered marker at
// the native-pixel point /v1/ground returns. Talks only to this origin. Text from the user or the model is
// always inserted with textContent, never as HTML.
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  image: null,        // {dataUrl, blobUrl, width, height, name}
  answers: [],        // {n, instruction, result, response, li, marker}
  active: null,
  scale: 1, tx: 0, ty: 0, fit: true,
  last: null,         // the last request body, for "copy as"
  model: "gta1",
};

const KEY = "gta1-api-key";
function apiKey() { return sessionStorage.getItem(KEY) || ""; }

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function showError(message) {
  const box = $("error");
  box.textContent = message;
  box.hidden = !message;
}

// This page's x-session-id: the server shares cached screenshots only within a session (--cache-scope
// session), so the page's second instruction on a screenshot reuses its encoding, and no other client's.
const SESSION = "playground-" + Array.from(crypto.getRandomValues(new Uint8Array(8)),
  (b) => b.toString(16).padStart(2, "0")).join("");

// One API call: JSON in and out; an error answer becomes an Error carrying the API's own message.
async function api(path, body) {
  const headers = {"x-session-id": SESSION};
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (apiKey()) headers["Authorization"] = "Bearer " + apiKey();
  let r;
  try {
    r = await fetch(path, {method: body === undefined ? "GET" : "POST", headers,
                           body: body === undefined ? undefined : JSON.stringify(body)});
  } catch (e) {
    throw new Error("the server could not be reached (" + e.message + ")");
  }
  let data = null;
  const text = await r.text();
  try { data = JSON.parse(text); } catch (_) { /* not JSON */ }
  if (!r.ok) {
    const msg = (data && data.error && data.error.message) || text || ("HTTP " + r.status);
    const err = new Error(msg);
    err.status = r.status;
    const retry = r.headers.get("Retry-After");
    if (retry) err.message += " (Retry-After: " + retry + " s)";
    throw err;
  }
  return data;
}

function askForKey(message) {
  $("keyform").hidden = false;
  showError(message);
  $("key").focus();
}

async function loadModel() {
  try {
    const m = await api("/v1/models");
    const d = (m.data || [])[0] || {};
    state.model = d.id || "gta1";
    $("model").textContent = "model: " + (d.id || "?") + " · profile: " + (d.profile || "?");
    const c = d.compute || {};
    const parts = [c.device, c.backend, c.dtype, c.quantize && c.quantize !== "none" ? c.quantize : null]
      .filter((x) => x);
    $("compute").textContent = parts.length ? "compute: " + parts.join(" · ") : "";
  } catch (e) {
    if (e.status === 401) askForKey(e.message);
    else showError(e.message);
  }
}

// ---- the screenshot ----------------------------------------------------------------------------------

function readAsDataUrl(blob) {
  return new Promise((resolve, reject) => {
    const r = new FileReader();
    r.onload = () => resolve(r.result);
    r.onerror = () => reject(new Error("the file could not be read"));
    r.readAsDataURL(blob);
  });
}

async function setImage(blob, name) {
  if (!blob) return;
  if (blob.type && !blob.type.startsWith("image/")) {
    showError("that is not an image (" + blob.type + "): use a PNG, JPEG or WebP screenshot");
    return;
  }
  showError("");
  const dataUrl = await readAsDataUrl(blob);
  if (state.image && state.image.blobUrl) URL.revokeObjectURL(state.image.blobUrl);
  const blobUrl = URL.createObjectURL(blob);
  const img = $("shot");
  await new Promise((resolve) => {
    img.onload = resolve;
    img.onerror = resolve;
    img.src = blobUrl;
  });
  state.image = {dataUrl, blobUrl, width: img.naturalWidth, height: img.naturalHeight, name: name || "screenshot.png"};
  clearAnswers();
  $("canvas").classList.add("loaded");
  $("placeholder").hidden = true;
  $("canvas").style.width = img.naturalWidth + "px";
  $("canvas").style.height = img.naturalHeight + "px";
  $("sizes").textContent = img.naturalWidth ? "native " + img.naturalWidth + "×" + img.naturalHeight : "";
  fitView();
  $("instruction").focus();
}

function clearAnswers() {
  state.answers = [];
  state.active = null;
  $("answers").replaceChildren();
  $("markers").replaceChildren();
}

$("file").addEventListener("change", (e) => {
  const f = e.target.files && e.target.files[0];
  if (f) setImage(f, f.name);
});

document.addEventListener("paste", (e) => {
  const items = (e.clipboardData && e.clipboardData.items) || [];
  for (const it of items) {
    if (it.kind === "file" && it.type.startsWith("image/")) {
      e.preventDefault();
      setImage(it.getAsFile(), "pasted.png");
      return;
    }
  }
});

const intake = $("intake");
for (const target of [intake, $("viewport")]) {
  target.addEventListener("dragover", (e) => { e.preventDefault(); intake.classList.add("over"); });
  target.addEventListener("dragleave", () => intake.classList.remove("over"));
  target.addEventListener("drop", (e) => {
    e.preventDefault();
    intake.classList.remove("over");
    const f = e.dataTransfer.files && e.dataTransfer.files[0];
    if (f) setImage(f, f.name);
  });
}

// One frame of the user's own screen. Browsers offer screen capture only to secure pages: https, or
// http on localhost.
$("capture").addEventListener("click", async () => {
  if (!window.isSecureContext || !navigator.mediaDevices || !navigator.mediaDevices.getDisplayMedia) {
    showError("Screen capture is not available here: browsers allow it only on secure pages (https, or " +
              "plain http on localhost or 127.0.0.1), and this page is " + location.origin + ". Paste or " +
              "drop a screenshot instead.");
    return;
  }
  let stream;
  try {
    stream = await navigator.mediaDevices.getDisplayMedia({video: true, audio: false});
  } catch (e) {
    showError("Screen capture was refused or cancelled (" + e.name + "). Paste or drop a screenshot instead.");
    return;
  }
  try {
    const video = document.createElement("video");
    video.muted = true;
    video.srcObject = stream;
    await video.play();
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    const c = document.createElement("canvas");
    c.width = video.videoWidth;
    c.height = video.videoHeight;
    c.getContext("2d").drawImage(video, 0, 0);
    const blob = await new Promise((r) => c.toBlob(r, "image/png"));
    await setImage(blob, "screen.png");
  } finally {
    stream.getTracks().forEach((t) => t.stop());
  }
});

// ---- zoom and pan: the canvas keeps the screenshot's native size; markers sit at percentages of it ----

function applyView() {
  const c = $("canvas");
  c.style.transform = "translate(" + state.tx + "px," + state.ty + "px) scale(" + state.scale + ")";
  c.style.setProperty("--inv", String(1 / state.scale));
  $("zoom-level").textContent = Math.round(state.scale * 100) + "%";
}

function fitView() {
  if (!state.image || !state.image.width) return;
  const v = $("viewport").getBoundingClientRect();
  const s = Math.min(v.width / state.image.width, v.height / state.image.height);
  state.scale = s > 0 ? s : 1;
  state.tx = (v.width - state.image.width * state.scale) / 2;
  state.ty = (v.height - state.image.height * state.scale) / 2;
  state.fit = true;
  applyView();
}

function zoomAt(factor, cx, cy) {
  const s = Math.min(Math.max(state.scale * factor, 0.05), 16);
  state.tx = cx - (cx - state.tx) * (s / state.scale);
  state.ty = cy - (cy - state.ty) * (s / state.scale);
  state.scale = s;
  state.fit = false;
  applyView();
}

const viewport = $("viewport");
viewport.addEventListener("wheel", (e) => {
  if (!state.image) return;
  e.preventDefault();
  const r = viewport.getBoundingClientRect();
  zoomAt(e.deltaY < 0 ? 1.15 : 1 / 1.15, e.clientX - r.left, e.clientY - r.top);
}, {passive: false});
let drag = null;
viewport.addEventListener("pointerdown", (e) => {
  if (!state.image || e.target.classList.contains("marker")) return;
  drag = {x: e.clientX, y: e.clientY, tx: state.tx, ty: state.ty};
  viewport.classList.add("dragging");
  viewport.setPointerCapture(e.pointerId);
});
viewport.addEventListener("pointermove", (e) => {
  if (!drag) return;
  state.tx = drag.tx + e.clientX - drag.x;
  state.ty = drag.ty + e.clientY - drag.y;
  state.fit = false;
  applyView();
});
viewport.addEventListener("pointerup", () => { drag = null; viewport.classList.remove("dragging"); });
const center = () => { const r = viewport.getBoundingClientRect(); return [r.width / 2, r.height / 2]; };
$("zoom-in").addEventListener("click", () => zoomAt(1.25, ...center()));
$("zoom-out").addEventListener("click", () => zoomAt(1 / 1.25, ...center()));
$("zoom-fit").addEventListener("click", fitView);
window.addEventListener("resize", () => { if (state.fit) fitView(); });

// ---- grounding ---------------------------------------------------------------------------------------

function round2(v) { return String(Math.round(v * 100) / 100); }
function fmt(ms) { return ms === undefined || ms === null ? "–" : (ms < 10 ? ms.toFixed(1) : Math.round(ms)) + " ms"; }

function select(answer) {
  for (const a of state.answers) {
    a.li.classList.toggle("active", a === answer);
    if (a.marker) a.marker.classList.toggle("active", a === answer);
    for (const b of a.boxes || []) b.classList.toggle("active", a === answer);
  }
  state.active = answer;
}

function addMarker(answer) {
  const r = answer.result;
  if (r.x === null || r.x === undefined || !state.image) return;
  const m = el("div", "marker", String(answer.n));
  m.dataset.index = String(answer.n);
  m.dataset.x = String(r.x);
  m.dataset.y = String(r.y);
  m.style.left = (100 * r.x / state.image.width) + "%";
  m.style.top = (100 * r.y / state.image.height) + "%";
  m.title = answer.instruction;
  m.addEventListener("click", () => select(answer));
  $("markers").appendChild(m);
  answer.marker = m;
}

// Zoom-in refinement: each step's crop as a box on the screenshot (step 0 is the whole screenshot).
function addZoomBoxes(answer) {
  const z = answer.result.zoom;
  if (!z || !state.image) return;
  const W = state.image.width, H = state.image.height;
  answer.boxes = [];
  z.steps.forEach((st, k) => {
    if (k === 0) return;
    const b = st.box;
    const d = el("div", "zoombox", String(k));
    d.dataset.index = String(answer.n);
    d.dataset.step = String(k);
    d.style.left = (100 * b.x1 / W) + "%";
    d.style.top = (100 * b.y1 / H) + "%";
    d.style.width = (100 * (b.x2 - b.x1) / W) + "%";
    d.style.height = (100 * (b.y2 - b.y1) / H) + "%";
    $("markers").appendChild(d);
    answer.boxes.push(d);
  });
}

function renderAnswer(answer) {
  const li = answer.li;
  li.classList.remove("pending");
  li.replaceChildren();
  const title = el("div", "title");
  title.appendChild(el("span", "n", answer.n + "."));
  title.appendChild(document.createTextNode(" " + answer.instruction));
  li.appendChild(title);
  if (answer.error) {
    li.appendChild(el("div", "meta", "error: " + answer.error));
    return;
  }
  const r = answer.result;
  const point = r.x === null || r.x === undefined
    ? "no point: " + (r.error || "the answer contains no point")
    : "(" + round2(r.x) + ", " + round2(r.y) + ") native px" +
      (r.point_resized ? " · (" + round2(r.point_resized.x) + ", " + round2(r.point_resized.y) + ") resized" : "");
  li.appendChild(el("div", "point", point));
  if (r.confidence !== null && r.confidence !== undefined) {
    li.appendChild(el("div", "meta", "confidence " + (100 * r.confidence).toFixed(1) + "%"));
  }
  li.appendChild(el("div", "raw", r.raw));
  if (r.zoom) {
    // Divs, not list items: the answers list's own items are one per instruction.
    const steps = el("div", "zoomsteps");
    r.zoom.steps.forEach((st, k) => {
      const b = st.box;
      steps.appendChild(el("div", "meta step", "step " + k + ": box (" + b.x1 + ", " + b.y1 + ")–(" + b.x2 + ", " + b.y2 + ") → (" +
        round2(st.x) + ", " + round2(st.y) + ")" +
        (st.confidence !== null && st.confidence !== undefined ? " · " + (100 * st.confidence).toFixed(1) + "%" : "") +
        " · " + fmt(st.time_ms)));
    });
    li.appendChild(steps);
    li.appendChild(el("div", "meta stopped", r.zoom.stopped));
  }
  const t = r.timings_ms || {};
  li.appendChild(el("div", "meta", "vision " + fmt(t.vision) + " · prefill " + fmt(t.prefill) + " · decode " +
                                   fmt(t.decode) + " · total " + fmt(t.total)));
  const c = t.cache || {};
  const reused = c.images_cached > 0 || c.prefix_tokens > 0;
  const cache = el("div", "meta cache" + (reused ? " reused" : ""),
                   reused ? "screenshot encoding reused from the cache" +
                            (c.prefix_tokens > 0 ? " (" + c.prefix_tokens + " prefix tokens)" : "")
                          : "screenshot encoded by this request");
  cache.dataset.reused = String(reused);
  li.appendChild(cache);
}

async function ground(instruction) {
  if (!state.image) { showError("Give a screenshot first: drop, paste, choose or capture one."); return; }
  showError("");
  const answer = {n: state.answers.length + 1, instruction, li: el("li", "pending")};
  answer.li.dataset.index = String(answer.n);
  answer.li.appendChild(el("div", "title", answer.n + ". " + instruction + " …"));
  answer.li.addEventListener("click", () => select(answer));
  state.answers.push(answer);
  $("answers").appendChild(answer.li);
  const image = state.image;
  const body = {image: image.dataUrl, instruction};
  const depth = Number($("refine").value);
  if (depth > 0) body.zoom = {depth};
  state.last = {instruction, name: image.name, depth};
  $("copy").hidden = false;
  try {
    const resp = await api("/v1/ground", body);
    // Another screenshot was given meanwhile: this answer belongs to the old one.
    if (state.image !== image) return;
    answer.response = resp;
    answer.result = resp.results[0];
    $("sizes").textContent = "native " + resp.original.width + "×" + resp.original.height + " · resized " +
                             resp.resized.width + "×" + resp.resized.height;
    addZoomBoxes(answer);
    addMarker(answer);
    renderAnswer(answer);
    select(answer);
  } catch (e) {
    if (state.image !== image) return;
    answer.error = e.message;
    renderAnswer(answer);
    showError(e.message);
    if (e.status === 401) askForKey(e.message);
  }
}

$("ask").addEventListener("submit", (e) => {
  e.preventDefault();
  const text = $("instruction").value.trim();
  if (!text) return;
  $("instruction").value = "";
  ground(text);
});

$("keyform").addEventListener("submit", (e) => {
  e.preventDefault();
  sessionStorage.setItem(KEY, $("key").value.trim());
  $("key").value = "";
  $("keyform").hidden = true;
  showError("");
  loadModel();
});

// ---- copy as ------------------------------------------------------------------------------------------

function pyString(s) { return JSON.stringify(s); }

function snippet(kind) {
  const l = state.last;
  if (!l) return "";
  const file = l.name.replace(/[^A-Za-z0-9._-]/g, "_") || "screenshot.png";
  const auth = apiKey() ? "$GTA1_API_KEY" : "";
  if (kind === "curl") {
    // An unquoted here-document: $(base64 ...) runs, and the instruction's \, $ and ` are escaped for it.
    const json = JSON.stringify(l.instruction).replace(/[\\$`]/g, (c) => "\\" + c);
    const zoom = l.depth > 0 ? ", \"zoom\": {\"depth\": " + l.depth + "}" : "";
    return "# " + file + ": the screenshot, saved where you run this\n" +
      "curl -s " + location.origin + "/v1/ground -H 'Content-Type: application/json'" +
      (auth ? " -H \"Authorization: Bearer $GTA1_API_KEY\"" : "") + " -d @- <<EOF\n" +
      "{\"image\": \"data:image/png;base64,$(base64 -w0 " + file + ")\", \"instruction\": " + json + zoom + "}\nEOF\n";
  }
  return "import base64, os\nfrom openai import OpenAI\n\n" +
    "client = OpenAI(base_url=" + pyString(location.origin + "/v1") + ", api_key=" +
    (auth ? "os.environ[\"GTA1_API_KEY\"]" : "\"none\"") + ")\n" +
    "image = base64.b64encode(open(" + pyString(file) + ", \"rb\").read()).decode()\n" +
    "# gta1's /v1/ground: the point in the screenshot's own pixels\n" +
    "r = client.post(\"/ground\", cast_to=dict,\n" +
    "                body={\"image\": \"data:image/png;base64,\" + image, \"instruction\": " + pyString(l.instruction) +
    (l.depth > 0 ? ", \"zoom\": {\"depth\": " + l.depth + "}" : "") + "})\n" +
    "print(r[\"results\"][0])\n";
}

async function copy(kind) {
  const text = snippet(kind);
  const pre = $("snippet");
  pre.textContent = text;
  pre.hidden = false;
  pre.dataset.kind = kind;
  try { await navigator.clipboard.writeText(text); } catch (_) { /* shown below instead */ }
}
$("copy-curl").addEventListener("click", () => copy("curl"));
$("copy-python").addEventListener("click", () => copy("python"));

loadModel();
