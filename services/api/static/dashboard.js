// The live dashboard: polls the API (GET /releases every 2 s, the selected release every 1 s).
// With CADFORGE_API_REQUIRE_KEY_FOR_READS it sends X-API-Key: open /#key=KEY once (the fragment never
// reaches the server or its logs; it is kept in sessionStorage and removed from the address bar), or
// type the key into the form shown on a 401. Images are then fetched with the header too.
"use strict";
const $ = (sel) => document.querySelector(sel);
const KEY_STORE = "cadforge-api-key";
let imageURLs = [];

function keyFromFragment() {
  const params = new URLSearchParams(location.hash.slice(1));
  const key = params.get("key");
  if (!key) return false;
  try { sessionStorage.setItem(KEY_STORE, key); } catch (err) { console.warn(err); }
  params.delete("key");
  const rest = params.toString();
  history.replaceState(null, "", location.pathname + location.search + (rest ? "#" + rest : ""));
  return true;
}
keyFromFragment();
window.addEventListener("hashchange", () => {  // #key=KEY typed into the open page
  if (!keyFromFragment()) return;
  $("#key-form").hidden = true;
  refreshList().then(refreshRelease);
});

function apiKey() {
  try { return sessionStorage.getItem(KEY_STORE); } catch (err) { return null; }
}

function authHeaders() {
  const key = apiKey();
  return key ? { "X-API-Key": key } : {};
}

function askForKey() {
  $("#key-form").hidden = false;
}

$("#key-form").addEventListener("submit", (event) => {
  event.preventDefault();
  const key = $("#key-input").value.trim();
  if (!key) return;
  try { sessionStorage.setItem(KEY_STORE, key); } catch (err) { console.warn(err); }
  $("#key-input").value = "";
  $("#key-form").hidden = true;
  refreshList().then(refreshRelease);
});
let selected = Number(new URLSearchParams(location.search).get("release")) || null;
let pinned = selected !== null;

function el(tag, attrs = {}, text = null) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (text !== null) node.textContent = text;
  return node;
}

function duration(s) {
  if (s === null || s === undefined) return "–";
  s = Math.round(s);
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  return (h ? h + "h " : "") + (h || m ? m + "m " : "") + sec + "s";
}

async function getJSON(url) {
  const response = await fetch(url, { cache: "no-store", headers: authHeaders() });
  if (response.status === 401) askForKey();
  if (!response.ok) throw new Error(url + ": HTTP " + response.status);
  return response.json();
}

async function showImage(img, url) {
  if (!apiKey()) { img.src = url; return; }  // reads are open: the browser fetches (and caches) it
  try {
    const response = await fetch(url, { headers: authHeaders() });
    if (response.status === 401) askForKey();
    if (!response.ok) throw new Error(url + ": HTTP " + response.status);
    const blobURL = URL.createObjectURL(await response.blob());
    imageURLs.push(blobURL);
    img.src = blobURL;
  } catch (err) { console.warn(err); }
}

async function refreshList() {
  try {
    const data = await getJSON("/releases?limit=50");
    const body = $("#releases tbody");
    body.replaceChildren();
    $("#no-releases").hidden = data.releases.length > 0;
    if (!pinned && data.releases.length) {
      const running = data.releases.find((r) => r.status === "running" || r.status === "packaging");
      selected = (running || data.releases[0]).id;
    }
    for (const r of data.releases) {
      const row = el("tr", { "data-id": r.id });
      row.append(el("td", {}, String(r.id)), el("td", {}, r.name));
      const status = el("td"); status.append(el("span", { class: "badge " + r.status }, r.status)); row.append(status);
      row.append(el("td", {}, r.accepted + " / " + r.samples));
      if (r.id === selected) row.classList.add("selected");
      row.addEventListener("click", () => { selected = r.id; pinned = true; refreshRelease(); refreshList(); });
      body.append(row);
    }
  } catch (err) { console.warn(err); }
}

function drawThroughput(points) {
  const line = $("#throughput-line");
  if (!points.length) { line.setAttribute("points", ""); $("#throughput-caption").textContent = ""; return; }
  const maxT = Math.max(1, points[points.length - 1].t), maxR = Math.max(...points.map((p) => p.rate), 0.001);
  line.setAttribute("points", points.map((p) => `${(p.t / maxT) * 396 + 2},${118 - (p.rate / maxR) * 110}`).join(" "));
  $("#throughput-caption").textContent = `peak ${maxR.toFixed(2)} samples/s over ${duration(maxT)}`;
}

async function refreshRelease() {
  if (selected === null) return;
  let d;
  try { d = await getJSON("/releases/" + selected); } catch (err) { console.warn(err); return; }
  $("#release").hidden = false;
  $("#release").dataset.releaseId = d.id;
  $("#release-name").textContent = `#${d.id} ${d.name}`;
  const status = $("#release-status"); status.textContent = d.status; status.className = "badge " + d.status;
  $("#accepted-total").textContent = d.accepted;
  $("#samples-total").textContent = d.samples;
  $("#rate").textContent = d.rate.toFixed(2);
  $("#eta").textContent = d.status === "complete" ? "done" : duration(d.eta_s);
  $("#elapsed").textContent = duration(d.elapsed_s);
  $("#queued").textContent = d.queued;
  $("#worker-count").textContent = d.active_workers.length;
  const levels = $("#levels"); levels.replaceChildren();
  for (const lvl of d.levels) {
    const row = el("div", { class: "level", "data-level": lvl.level });
    const bar = el("div", { class: "bar" }), fill = el("div", { class: "fill" });
    fill.style.width = (100 * lvl.share).toFixed(1) + "%";
    bar.append(fill);
    row.append(el("span", {}, "L" + lvl.level), bar, el("span", { class: "count" }, `${lvl.accepted} / ${lvl.target}`));
    levels.append(row);
  }
  drawThroughput(d.throughput);
  const failures = $("#failures tbody"); failures.replaceChildren();
  const reasons = Object.entries(d.failures);
  $("#no-failures").hidden = reasons.length > 0;
  for (const [reason, n] of reasons) {
    const row = el("tr", { "data-reason": reason }); row.append(el("td", {}, reason), el("td", {}, String(n))); failures.append(row);
  }
  const workers = $("#workers"); workers.replaceChildren();
  for (const w of d.active_workers) workers.append(el("li", {}, w));
  const recent = $("#recent");
  const wanted = d.recent.map((s) => s.sample_id).join(",");
  if (recent.dataset.samples !== wanted) {
    recent.dataset.samples = wanted;
    recent.replaceChildren();
    for (const u of imageURLs) URL.revokeObjectURL(u);
    imageURLs = [];
    for (const s of d.recent) {
      const fig = el("figure", { "data-sample": s.sample_id });
      const img = el("img", { alt: `isometric view of ${s.sample_id}` });
      showImage(img, s.image);  // src first (at once when reads are open), then lazy, as before
      img.setAttribute("loading", "lazy");
      fig.append(img, el("figcaption", {}, `${s.sample_id} · L${s.level} · ${s.template}`));
      recent.append(fig);
    }
  }
  const error = $("#error"); error.hidden = !d.error; error.textContent = d.error || "";
  $("#updated").textContent = "updated " + new Date().toLocaleTimeString();
}

async function refreshHealth() {
  try {
    const h = await getJSON("/healthz");
    $("#health").textContent = h.status; $("#health").className = "badge " + (h.status === "ok" ? "ok" : "down");
  } catch (err) { $("#health").textContent = "down"; $("#health").className = "badge down"; }
}

refreshList().then(refreshRelease);
refreshHealth();
setInterval(refreshList, 2000);
setInterval(refreshRelease, 1000);
setInterval(refreshHealth, 5000);
