// The latticeray page: lists volumes and jobs (polled), uploads volumes, submits jobs and
// turns a finished job's camera. Plain script, no build step; every API call carries the
// token kept in sessionStorage, asked for when the service answers 401.
"use strict";

const POLL_MS = 1000;
const TOKEN_KEY = "latticeray-token";
const FOV_DEG = 30;
const DRAG_DEG_PER_PX = 0.4;
const KEY_STEP_DEG = 15;
// Azimuth (around z, from +x) and elevation in degrees of the preset cameras.
const PRESETS = {
  front: [-90, 0],
  side: [0, 0],
  top: [-90, 89],
  oblique: [-55, 30],
};

const state = {
  volumes: new Map(),
  jobs: new Map(),
  images: new Map(),
  viewing: null,
  shownImage: null,
  wantedVolume: null,
  tokenPrompt: null,
};

const $ = (id) => document.getElementById(id);

function announce(text) {
  $("announce").textContent = text;
}

function short(id) {
  return id.length > 12 ? id.slice(0, 12) + "…" : id;
}

// ---- token and API ---------------------------------------------------------------

function askToken(rejected) {
  if (!state.tokenPrompt) {
    state.tokenPrompt = new Promise((resolve) => {
      const form = $("token-form");
      $("token-hint").textContent = rejected
        ? "That token was not accepted. Enter the service's token (LATTICERAY_TOKEN)."
        : "This service needs its token (LATTICERAY_TOKEN). It is kept in this tab only.";
      form.hidden = false;
      $("token-input").focus();
      form.onsubmit = (event) => {
        event.preventDefault();
        sessionStorage.setItem(TOKEN_KEY, $("token-input").value.trim());
        form.hidden = true;
        state.tokenPrompt = null;
        announce("Token set.");
        resolve();
      };
    });
  }
  return state.tokenPrompt;
}

async function api(path, options = {}) {
  for (;;) {
    const token = sessionStorage.getItem(TOKEN_KEY);
    const headers = Object.assign({}, options.headers);
    if (token) headers.Authorization = "Bearer " + token;
    const response = await fetch(path, Object.assign({}, options, { headers }));
    if (response.status !== 401) return response;
    // Another call may have stored a newer token meanwhile: only a rejected one goes.
    if (sessionStorage.getItem(TOKEN_KEY) === token) sessionStorage.removeItem(TOKEN_KEY);
    await askToken(Boolean(token));
  }
}

async function apiJson(path, options) {
  const response = await api(path, options);
  const body = await response.json().catch(() => ({}));
  if (!response.ok) {
    throw new Error(body.error ? body.error.message : `${response.status} ${response.statusText}`);
  }
  return body;
}

async function objectUrl(path) {
  const response = await api(path);
  if (!response.ok) throw new Error(`${path}: ${response.status}`);
  return URL.createObjectURL(await response.blob());
}

// ---- small helpers -------------------------------------------------------------

function element(tag, props = {}, children = []) {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children);
  return node;
}

function keyed(list, key, make) {
  let node = list.querySelector(`[data-key="${key}"]`);
  if (!node) {
    node = make();
    node.dataset.key = key;
    list.prepend(node);
  }
  return node;
}

const add = (a, b) => a.map((v, i) => v + b[i]);
const sub = (a, b) => a.map((v, i) => v - b[i]);
const scale = (a, s) => a.map((v) => v * s);
const dot = (a, b) => a.reduce((sum, v, i) => sum + v * b[i], 0);
const cross = (a, b) => [
  a[1] * b[2] - a[2] * b[1],
  a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0],
];
const unit = (a) => scale(a, 1 / Math.hypot(...a));
const radians = (deg) => (deg * Math.PI) / 180;

// Rodrigues: `v` turned by `angle` radians around the unit `axis`.
function rotate(v, axis, angle) {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  return add(add(scale(v, c), scale(cross(axis, v), s)), scale(axis, dot(axis, v) * (1 - c)));
}

// ---- cameras -------------------------------------------------------------------

// A preset camera looking at the centre of the volume's box, far enough to see all of it.
function presetCamera(volume, preset) {
  const [az, el] = PRESETS[preset].map(radians);
  const extent = volume.dims.map((n, i) => (n - 1) * volume.spacing[i]);
  const target = scale(extent, 0.5);
  const distance = (0.5 * Math.hypot(...extent)) / Math.sin(radians(FOV_DEG / 2)) * 1.05;
  const direction = [Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el)];
  return { eye: add(target, scale(direction, distance)), target, up: [0, 0, 1], fov_deg: FOV_DEG };
}

// The camera turned around its target: `azimuth` degrees around `up`, `elevation` towards
// it, never past 1° from either pole so `up` stays usable.
function turnedCamera(camera, azimuth, elevation) {
  const up = unit(camera.up || [0, 0, 1]);
  let offset = rotate(sub(camera.eye, camera.target), up, radians(azimuth));
  const polar = Math.acos(Math.max(-1, Math.min(1, dot(unit(offset), up))));
  const wanted = Math.max(radians(1), Math.min(radians(179), polar - radians(elevation)));
  const side = cross(offset, up);
  if (Math.hypot(...side) > 0) offset = rotate(offset, unit(side), polar - wanted);
  return Object.assign({}, camera, { eye: add(camera.target, offset) });
}

// ---- volumes -------------------------------------------------------------------

function volumeSummary(volume) {
  const what = volume.synthetic ? `synthetic ${volume.synthetic.kind}` : "samples";
  return `${volume.dims.join("×")} ${what}, spacing ${volume.spacing.join(", ")}`;
}

function showVolume(volume) {
  const item = keyed($("volume-list"), volume.id, () => element("li"));
  item.textContent = `${short(volume.id)}: ${volumeSummary(volume)}`;
  item.title = volume.id;
  const select = $("job-volume");
  if (!select.querySelector(`[value="${volume.id}"]`)) {
    select.prepend(element("option", { value: volume.id, textContent: item.textContent }));
  }
}

function showVolumes(volumes) {
  for (const volume of volumes) {
    state.volumes.set(volume.id, volume);
    showVolume(volume);
  }
  if (state.wantedVolume && state.volumes.has(state.wantedVolume)) {
    $("job-volume").value = state.wantedVolume;
    state.wantedVolume = null;
  }
  if ($("job-volume").selectedIndex < 0 && volumes.length) $("job-volume").selectedIndex = 0;
}

function rawQuery() {
  const params = new URLSearchParams({
    dims: $("raw-dims").value.trim(),
    dtype: $("raw-dtype").value,
    spacing: $("raw-spacing").value.trim(),
    endian: $("raw-endian").value,
  });
  return "?" + params;
}

async function uploadVolume(event) {
  event.preventDefault();
  const file = $("upload-file").files[0];
  if (!file) return announce("Choose a file to upload.");
  const query = $("upload-raw").checked ? rawQuery() : "";
  const type = /\.zip$/i.test(file.name) ? "application/zip" : "application/octet-stream";
  announce(`Uploading ${file.name}…`);
  const volume = await apiJson("/v1/volumes" + query, {
    method: "POST",
    headers: { "Content-Type": type },
    body: file,
  });
  state.wantedVolume = volume.id;
  announce(`Volume ${short(volume.id)} added: ${volumeSummary(volume)}.`);
  await refresh();
}

async function createSynthetic(event) {
  event.preventDefault();
  const n = Number($("synthetic-size").value);
  const volume = await apiJson("/v1/volumes/synthetic", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ kind: $("synthetic-kind").value, size: [n, n, n] }),
  });
  state.wantedVolume = volume.id;
  announce(`Volume ${short(volume.id)} added: ${volumeSummary(volume)}.`);
  await refresh();
}

// ---- jobs ----------------------------------------------------------------------

function formScene() {
  const volume = state.volumes.get($("job-volume").value);
  if (!volume) throw new Error("add a volume first");
  const size = Number($("job-size").value);
  const scene = {
    volume: volume.id,
    lattice: { kind: $("job-lattice").value, density: Number($("job-density").value) },
    surface: { estimator: $("job-estimator").value },
    camera: presetCamera(volume, $("job-camera").value),
    image: { width: size, height: size, antialias: Number($("job-antialias").value) },
    outputs: ["color"],
  };
  if ($("job-iso").value !== "") scene.iso = Number($("job-iso").value);
  return scene;
}

async function submitScene(scene) {
  const job = await apiJson("/v1/jobs", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(scene),
  });
  state.viewing = job.id;
  announce(`Job ${short(job.id)} queued.`);
  await refresh();
  return job;
}

async function submitJob(event) {
  event.preventDefault();
  await submitScene(formScene());
}

async function cancelJob(id) {
  await apiJson(`/v1/jobs/${id}`, { method: "DELETE" });
  await refresh();
}

function jobItem() {
  const thumb = element("img", { className: "thumb", alt: "" });
  const open = element("button", { type: "button", className: "open" }, [thumb, element("span")]);
  const progress = element("progress", { max: 1, value: 0 });
  const cancel = element("button", { type: "button", className: "cancel", textContent: "Cancel" });
  return element("li", {}, [open, progress, element("span", { className: "status" }), cancel,
    element("p", { className: "error" })]);
}

async function showThumbnail(item, job) {
  const thumb = item.querySelector(".thumb");
  if (job.status !== "succeeded" || thumb.getAttribute("src")) return;
  thumb.src = await jobImage(job.id);
  thumb.alt = `Image of job ${short(job.id)}`;
}

function showJob(job) {
  const item = keyed($("job-list"), job.id, jobItem);
  const name = short(job.id);
  const percent = Math.round(job.progress * 100);
  item.querySelector(".open span").textContent = name;
  item.querySelector(".open").onclick = () => viewJob(job.id);
  item.querySelector(".open").setAttribute("aria-label", `Show job ${name}, ${job.status}`);
  const progress = item.querySelector("progress");
  progress.value = job.progress;
  progress.setAttribute("aria-label", `Progress of job ${name}`);
  item.querySelector(".status").textContent = `${job.status} ${percent}%`;
  item.querySelector(".status").dataset.status = job.status;
  const cancel = item.querySelector(".cancel");
  cancel.hidden = job.status !== "queued" && job.status !== "running";
  cancel.onclick = () => cancelJob(job.id).catch(failed);
  cancel.setAttribute("aria-label", `Cancel job ${name}`);
  item.querySelector(".error").textContent = job.error || "";
  showThumbnail(item, job).catch(failed);
}

function noteChange(job) {
  const before = state.jobs.get(job.id);
  if (before && before.status !== job.status) announce(`Job ${short(job.id)} ${job.status}.`);
}

function showJobs(jobs) {
  for (const job of jobs) {
    noteChange(job);
    state.jobs.set(job.id, job);
    showJob(job);
  }
  if (state.viewing) showViewer(state.jobs.get(state.viewing)).catch(failed);
}

// ---- the viewer ----------------------------------------------------------------

async function jobImage(id, frame) {
  const path = frame === undefined ? `/v1/jobs/${id}/image.png` : `/v1/jobs/${id}/frames/${frame}/image.png`;
  if (!state.images.has(path)) state.images.set(path, objectUrl(path));
  return state.images.get(path);
}

function viewJob(id) {
  state.viewing = id;
  showViewer(state.jobs.get(id)).catch(failed);
  $("viewer-image").focus();
}

function ms(value) {
  return value === undefined ? "–" : `${value.toFixed(1)} ms`;
}

function statRows(stats) {
  const t = stats.timings_ms || {};
  const rows = [
    ["total", ms(t.total)],
    ["render", ms(t.render)],
    ["from the cache", (stats.cached || []).join(", ") || "nothing"],
    ["samples", stats.samples],
    ["surface cells", stats.surface_cells],
    ["rays", stats.rays],
    ["hits", stats.hits],
  ];
  const steps = stats.steps_per_ray;
  if (steps) rows.push(["steps per ray", `${steps.mean.toFixed(2)} mean, ${steps.max} max`]);
  return rows;
}

function showStats(stats) {
  const list = $("viewer-stats");
  list.replaceChildren(...statRows(stats).flatMap(([k, v]) => [element("dt", { textContent: k }), element("dd", { textContent: String(v) })]));
  $("viewer-stats-json").textContent = JSON.stringify(stats, null, 2);
}

function downloadLink(path, name) {
  const link = element("a", { href: path, textContent: name, download: name });
  link.onclick = async (event) => {
    event.preventDefault();
    const url = await objectUrl(path);
    element("a", { href: url, download: name }).click();
  };
  return link;
}

function showFrames(job) {
  const frames = (job.stats && job.stats.frames) || [];
  const buttons = frames.length > 1 ? frames.map((_, k) => {
    const button = element("button", { type: "button", textContent: `frame ${k}` });
    button.onclick = () => showImage(job, k).catch(failed);
    return button;
  }) : [];
  $("viewer-frames").replaceChildren(...buttons);
}

async function showImage(job, frame) {
  const url = await jobImage(job.id, frame);
  const image = $("viewer-image");
  if (image.getAttribute("src") !== url) image.src = url;
  const which = frame === undefined ? "" : `, frame ${frame}`;
  image.alt = `Image of job ${short(job.id)}${which}`;
  state.shownImage = job.id;
}

async function showViewer(job) {
  if (!job) return;
  $("viewer-empty").hidden = true;
  $("viewer").hidden = false;
  $("viewer").dataset.job = job.id;
  $("viewer-status").textContent = `Job ${short(job.id)}: ${job.status}` + (job.error ? ` (${job.error})` : "");
  if (job.status !== "succeeded" || state.shownImage === job.id) return;
  await showImage(job);
  showStats(job.stats || {});
  showFrames(job);
  $("viewer-links").replaceChildren(
    ...["image.png", "stats"].map((f) => downloadLink(`/v1/jobs/${job.id}/${f}`, f)),
  );
}

// The job on show, submitted again with its camera turned.
async function turnView(azimuth, elevation) {
  const job = state.jobs.get(state.shownImage);
  if (!job || !job.scene) return;
  const scene = Object.assign({}, job.scene);
  const camera = scene.camera || (scene.cameras && scene.cameras[0]);
  if (!camera) return;
  delete scene.cameras;
  scene.camera = turnedCamera(camera, azimuth, elevation);
  await submitScene(scene);
}

function watchDrag(image) {
  let start = null;
  image.addEventListener("pointerdown", (event) => {
    start = [event.clientX, event.clientY];
    image.setPointerCapture(event.pointerId);
    event.preventDefault();
  });
  image.addEventListener("pointerup", (event) => {
    if (!start) return;
    const [dx, dy] = [event.clientX - start[0], event.clientY - start[1]];
    start = null;
    if (Math.hypot(dx, dy) < 3) return;
    turnView(-dx * DRAG_DEG_PER_PX, dy * DRAG_DEG_PER_PX).catch(failed);
  });
}

function watchKeys(image) {
  const steps = {
    ArrowLeft: [KEY_STEP_DEG, 0],
    ArrowRight: [-KEY_STEP_DEG, 0],
    ArrowUp: [0, -KEY_STEP_DEG],
    ArrowDown: [0, KEY_STEP_DEG],
  };
  image.addEventListener("keydown", (event) => {
    const step = steps[event.key];
    if (!step) return;
    event.preventDefault();
    turnView(...step).catch(failed);
  });
}

// ---- start ---------------------------------------------------------------------

function failed(error) {
  announce(`Error: ${error.message}`);
}

async function refresh() {
  const [volumes, jobs] = await Promise.all([apiJson("/v1/volumes"), apiJson("/v1/jobs")]);
  showVolumes(volumes.volumes);
  showJobs(jobs.jobs);
}

async function poll() {
  await refresh().catch(failed);
  setTimeout(poll, POLL_MS);
}

function handle(form, action) {
  form.addEventListener("submit", (event) => {
    const button = form.querySelector("button[type=submit]");
    button.disabled = true;
    action(event).catch(failed).finally(() => { button.disabled = false; });
  });
}

function start() {
  $("upload-raw").addEventListener("change", (event) => {
    $("raw-fields").disabled = !event.target.checked;
  });
  handle($("upload-form"), uploadVolume);
  handle($("synthetic-form"), createSynthetic);
  handle($("job-form"), submitJob);
  watchDrag($("viewer-image"));
  watchKeys($("viewer-image"));
  poll();
}

start();
