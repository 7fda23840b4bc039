// mcmot viewer: one session live, from GET /v1/sessions/{id}/events.
//
// The bearer token stays in this tab (sessionStorage) and travels only in the Authorization
// header, never in a URL. EventSource cannot send headers, so the event stream is read with
// fetch() and parsed here. The session id may be in the URL: `/viewer#session=ID`.
"use strict";

const TRAIL_LENGTH = 30; // positions kept per track for its path on the map
const RETRY_MS = 2000; // before reconnecting a stream that broke while its session lives
const SVG = "http://www.w3.org/2000/svg";
const TOKEN_KEY = "mcmot-viewer-token";

const $ = (id) => document.getElementById(id);

const view = {
  info: null, // the watched session's SessionInfo
  abort: null, // ends the current stream
  trails: new Map(), // track id -> [[x, y], ...] on the ground, oldest first
  timestep: null,
  events: 0,
  frames: 0,
  map: null, // ground -> map coordinates
};

// The same colour per id as the repo's pictures (src/viz/palette.rs: HSV, s 0.85, v 1).
function colour(id) {
  const hue = ((id * 0.618033988749895) % 1) * 360;
  return `hsl(${hue.toFixed(1)} 100% 57.5%)`;
}

function setState(state, message) {
  document.body.dataset.state = state;
  $("status").textContent = message;
}

function authHeaders() {
  const token = $("token").value.trim();
  return token ? { Authorization: `Bearer ${token}` } : {};
}

class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

async function api(path, options = {}) {
  const response = await fetch(path, {
    ...options,
    cache: "no-store",
    headers: { ...authHeaders(), ...(options.headers || {}) },
  });
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try {
      const body = await response.json();
      message = `${response.status} ${body.error.code}: ${body.error.message}`;
    } catch (_) {
      // Not the API's error shape; the status says enough.
    }
    throw new ApiError(response.status, message);
  }
  return response;
}

function sessionInHash() {
  const match = /(?:^#|&)session=([0-9a-f]+)/.exec(location.hash);
  return match ? match[1] : null;
}

async function listSessions() {
  const select = $("session");
  try {
    const { sessions } = await (await api("/v1/sessions")).json();
    const wanted = (view.info && view.info.session_id) || sessionInHash() || select.value;
    select.replaceChildren(
      ...sessions.map((s) => {
        const option = document.createElement("option");
        option.value = s.session_id;
        const cameras = s.cameras.map((c) => c.id).join(", ");
        const last = s.last_timestep === null ? "no timestep yet" : `timestep ${s.last_timestep}`;
        option.textContent = `${s.session_id.slice(0, 8)}… ${s.scene || "inline"} (${cameras}), ${last}`;
        option.selected = s.session_id === wanted;
        return option;
      }),
    );
    if (!view.info) {
      setState("idle", sessions.length ? "Pick a session and watch it." : "No session is open.");
    }
    return sessions;
  } catch (error) {
    setState("error", `Cannot list the sessions: ${error.message}`);
    return [];
  }
}

async function watch(id) {
  if (view.abort) view.abort.abort();
  view.abort = new AbortController();
  const { signal } = view.abort;
  Object.assign(view, { info: null, trails: new Map(), timestep: null, events: 0, frames: 0 });
  history.replaceState(null, "", `#session=${id}`);
  document.body.dataset.session = id;
  setState("connecting", `Connecting to session ${id.slice(0, 8)}…`);
  try {
    view.info = await (await api(`/v1/sessions/${id}`, { signal })).json();
  } catch (error) {
    if (!signal.aborted) setState("error", `Cannot open session ${id.slice(0, 8)}…: ${error.message}`);
    return;
  }
  buildMap(view.info.area);
  buildCameras(view.info.cameras);
  $("no-frames").hidden = view.info.viewer_frames;
  while (!signal.aborted) {
    try {
      await stream(id, signal);
    } catch (error) {
      if (signal.aborted) return;
      if (error instanceof ApiError) {
        setState("error", `The stream stopped: ${error.message}`);
        return;
      }
    }
    if (signal.aborted) return;
    // The stream ended: the session closed, the server drains, or the network broke.
    try {
      await api(`/v1/sessions/${id}`, { signal });
    } catch (error) {
      if (signal.aborted) return;
      if (error instanceof ApiError && error.status === 404) {
        setState("closed", `Session ${id.slice(0, 8)}… closed; its last timestep stays shown.`);
        return;
      }
    }
    setState("connecting", "The stream broke; reconnecting…");
    await new Promise((resolve) => setTimeout(resolve, RETRY_MS));
  }
}

// Server-Sent Events over fetch: blocks end with a blank line; `event:` and `data:` fields;
// lines starting with ':' are keep-alive comments.
async function stream(id, signal) {
  const response = await api(`/v1/sessions/${id}/events`, {
    signal,
    headers: { Accept: "text/event-stream" },
  });
  setState("live", `Watching session ${id.slice(0, 8)}… live.`);
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buffer += value.replace(/\r\n?/g, "\n");
    let end;
    while ((end = buffer.indexOf("\n\n")) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let name = "message";
      const data = [];
      for (const line of block.split("\n")) {
        if (line.startsWith(":")) continue;
        const colon = line.indexOf(":");
        const field = colon < 0 ? line : line.slice(0, colon);
        const text = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
        if (field === "event") name = text;
        if (field === "data") data.push(text);
      }
      if (name === "timestep" && data.length) show(JSON.parse(data.join("\n")));
    }
  }
}

function svg(tag, attributes = {}, text = null) {
  const element = document.createElementNS(SVG, tag);
  for (const [key, value] of Object.entries(attributes)) element.setAttribute(key, value);
  if (text !== null) element.textContent = text;
  return element;
}

// The longer side of the area runs across the map (as in the repo's bird's-eye pictures),
// the other upwards.
function buildMap(area) {
  const alongY = area.ymax - area.ymin >= area.xmax - area.xmin;
  const [across, up] = alongY ? ["y", "x"] : ["x", "y"];
  const lo = { x: area.xmin, y: area.ymin };
  const hi = { x: area.xmax, y: area.ymax };
  const width = hi[across] - lo[across];
  const height = hi[up] - lo[up];
  view.map = {
    unit: Math.max(width, height) / 60, // text and strokes scale with the area
    at: (x, y) => {
      const p = { x, y };
      return [p[across] - lo[across], hi[up] - p[up]];
    },
  };
  const u = view.map.unit;
  const pad = 3 * u;
  const map = $("map");
  map.setAttribute("viewBox", `${-2 * pad} ${-pad} ${width + 3 * pad} ${height + 3 * pad}`);
  const ground = svg("g");
  ground.append(svg("rect", { class: "ground", x: 0, y: 0, width, height }));
  const step = niceStep(Math.max(width, height));
  const grid = svg("g", { class: "grid", "stroke-width": u / 6 });
  const axis = svg("g", { class: "axis", "font-size": 1.6 * u });
  for (let v = Math.ceil(lo[across] / step) * step; v <= hi[across]; v += step) {
    const x = v - lo[across];
    grid.append(svg("line", { x1: x, y1: 0, x2: x, y2: height }));
    axis.append(svg("text", { x, y: height + 2 * u, "text-anchor": "middle" }, `${+v.toFixed(2)}`));
  }
  for (let v = Math.ceil(lo[up] / step) * step; v <= hi[up]; v += step) {
    const y = hi[up] - v;
    grid.append(svg("line", { x1: 0, y1: y, x2: width, y2: y }));
    axis.append(svg("text", { x: -u, y: y + 0.5 * u, "text-anchor": "end" }, `${+v.toFixed(2)}`));
  }
  axis.append(svg("text", { x: width, y: height + 2.8 * u + 1.6 * u, "text-anchor": "end" }, `${across} (m)`));
  axis.append(svg("text", { x: -u, y: -u, "text-anchor": "end" }, `${up} (m)`));
  map.replaceChildren(ground, grid, axis, svg("g", { id: "tracks" }));
}

function niceStep(span) {
  for (const step of [1, 2, 5, 10, 20, 50]) if (span / step <= 12) return step;
  return 100;
}

function buildCameras(cameras) {
  $("cameras").replaceChildren(
    ...cameras.map((camera) => {
      const figure = document.createElement("figure");
      figure.className = "camera";
      figure.dataset.camera = camera.id;
      figure.dataset.timestep = "";
      const frame = document.createElement("div");
      frame.className = "frame";
      frame.style.aspectRatio = `${camera.width} / ${camera.height}`;
      const image = document.createElement("img");
      image.alt = `camera ${camera.id}`;
      // Boxes are in the camera's calibrated pixels, whatever size its frame comes at.
      const boxes = svg("svg", {
        class: "boxes",
        viewBox: `0 0 ${camera.width} ${camera.height}`,
        preserveAspectRatio: "none",
      });
      frame.append(image, boxes);
      const caption = document.createElement("figcaption");
      caption.textContent = camera.id;
      figure.append(frame, caption);
      return figure;
    }),
  );
}

function show(event) {
  if (!view.info || event.session_id !== view.info.session_id) return;
  // A reconnect may repeat the last timestep; never step back.
  if (view.timestep !== null && (event.timestep === null || event.timestep < view.timestep)) return;
  view.timestep = event.timestep;
  view.events += 1;
  const live = new Set(event.tracks.map((t) => t.track_id));
  for (const id of view.trails.keys()) if (!live.has(id)) view.trails.delete(id);
  for (const track of event.tracks) {
    const trail = view.trails.get(track.track_id) || [];
    trail.push([track.cylinder.x, track.cylinder.y]);
    if (trail.length > TRAIL_LENGTH) trail.shift();
    view.trails.set(track.track_id, trail);
  }
  drawTracks(event.tracks);
  drawBoxes(event.tracks);
  for (const frame of event.frames) {
    const figure = document.querySelector(`.camera[data-camera="${CSS.escape(frame.camera)}"]`);
    if (!figure) continue;
    figure.querySelector("img").src = `data:image/jpeg;base64,${frame.jpeg_base64}`;
    figure.dataset.timestep = event.timestep;
    view.frames += 1;
  }
  $("timestep").textContent = event.timestep === null ? "" : `· timestep ${event.timestep}`;
  Object.assign(document.body.dataset, {
    timestep: event.timestep === null ? "" : event.timestep,
    events: view.events,
    tracks: event.tracks.length,
    frames: view.frames,
  });
}

function drawTracks(tracks) {
  const u = view.map.unit;
  const layer = $("tracks");
  layer.replaceChildren(
    ...tracks.map((track) => {
      const id = track.track_id;
      const paint = colour(id);
      const group = svg("g", { class: `track ${track.status}`, "data-track-id": id });
      const points = view.trails.get(id).map(([x, y]) => view.map.at(x, y).join(","));
      group.append(svg("polyline", {
        class: "trail",
        points: points.join(" "),
        stroke: paint,
        "stroke-width": u / 3,
      }));
      const [cx, cy] = view.map.at(track.cylinder.x, track.cylinder.y);
      group.append(svg("circle", {
        cx,
        cy,
        r: track.cylinder.radius,
        fill: paint,
        "fill-opacity": 0.35,
        stroke: paint,
        "stroke-width": u / 4,
      }));
      group.append(svg("text", {
        x: cx + track.cylinder.radius + u / 2,
        y: cy - track.cylinder.radius,
        fill: paint,
        "font-size": 2 * u,
        "stroke-width": u / 5,
      }, `${id}`));
      return group;
    }),
  );
}

function drawBoxes(tracks) {
  for (const figure of document.querySelectorAll(".camera")) {
    const camera = view.info.cameras.find((c) => c.id === figure.dataset.camera);
    const scale = camera.height / 20; // label size and line width, in the camera's pixels
    const boxes = [];
    for (const track of tracks) {
      if (track.status === "inactive") continue;
      const seen = track.boxes.find((b) => b.camera === camera.id);
      if (!seen || !seen.visible || !seen.bbox) continue;
      const [x1, y1, x2, y2] = seen.bbox;
      const paint = colour(track.track_id);
      const group = svg("g", { class: "box", "data-track-id": track.track_id });
      group.append(svg("rect", {
        x: x1,
        y: y1,
        width: x2 - x1,
        height: y2 - y1,
        stroke: paint,
        "stroke-width": scale / 4,
      }));
      group.append(svg("text", {
        x: x1,
        y: Math.max(y1 - scale / 4, scale),
        fill: paint,
        "font-size": scale,
        "stroke-width": scale / 8,
      }, `${track.track_id}`));
      boxes.push(group);
    }
    figure.querySelector("svg.boxes").replaceChildren(...boxes);
    figure.dataset.boxes = boxes.length;
  }
}

// Lists the sessions, then watches the one the URL names, if it is open to this token.
async function openFromHash() {
  const sessions = await listSessions();
  const wanted = sessionInHash();
  if (!wanted || (view.info && view.info.session_id === wanted)) return;
  if (sessions.some((s) => s.session_id === wanted)) watch(wanted);
  else if (document.body.dataset.state !== "error") {
    setState("error", `No session ${wanted.slice(0, 8)}… is open to this token.`);
  }
}

function start() {
  const token = $("token");
  token.value = sessionStorage.getItem(TOKEN_KEY) || "";
  token.addEventListener("change", () => {
    sessionStorage.setItem(TOKEN_KEY, token.value.trim());
    openFromHash();
  });
  $("refresh").addEventListener("click", () => listSessions());
  $("controls").addEventListener("submit", (event) => {
    event.preventDefault();
    if ($("session").value) watch($("session").value);
  });
  openFromHash();
}

start();
