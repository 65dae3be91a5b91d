// The vlp-web page: draws the room and the receivers from vlp-web's server-sent events
// ("map" once per connection, then "state"). Every text that comes from the pipeline
// (receiver and LED ids, statuses) goes into the page as textContent or a canvas
// string, never as HTML.
'use strict';

const COLORS = ['#1565c0', '#c62828', '#2e7d32', '#6a1b9a', '#ef6c00', '#00838f', '#5d4037', '#ad1457'];
const TRAIL_MAX = 1000;   // points kept per receiver in the page
const ELLIPSE_K = 2.4477; // 95 % of a 2-D Gaussian: sqrt(chi2_2(0.95))

const view = { map: null, receivers: new Map(), noise: {}, chart: null, chartKey: '' };

function logTick(v) {
  if (v === null || !(v > 0)) return '';
  const e = Math.log10(v);
  if (Math.abs(e - Math.round(e)) > 1e-9) return '';  // label the decades only
  return e >= -2 && e <= 2 ? String(Number(v.toPrecision(1))) : v.toExponential(0);
}
function color(i) { return COLORS[i % COLORS.length]; }
function fmt(v, digits) { return typeof v === 'number' && Number.isFinite(v) ? v.toFixed(digits) : '-'; }

function receiverOf(id) {
  let r = view.receivers.get(id);
  if (!r) {
    r = { index: view.receivers.size, latest: null, trail: [] };
    view.receivers.set(id, r);
  }
  return r;
}

function applyState(s) {
  // Every state event lists all receivers: one it no longer lists was forgotten
  // (receiver_expiry_s) or displaced, and goes from the page too.
  const listed = new Set(s.receivers.map((rx) => rx.id));
  for (const id of view.receivers.keys()) {
    if (!listed.has(id)) {
      view.receivers.delete(id);
      delete view.noise[id];
    }
  }
  for (const rx of s.receivers) {
    const r = receiverOf(rx.id);
    r.latest = rx;
    for (const p of rx.trail) r.trail.push(p);
    if (r.trail.length > TRAIL_MAX) r.trail.splice(0, r.trail.length - TRAIL_MAX);
  }
  for (const [id, leds] of Object.entries(s.noise)) view.noise[id] = leds;
}

// Room coordinates (m, y up) to canvas pixels.
function transform(canvas) {
  const [w, h] = view.map.size_m;
  const pad = 30;
  const scale = Math.min((canvas.width - 2 * pad) / w, (canvas.height - 2 * pad) / h);
  return { scale, x: (x) => pad + x * scale, y: (y) => canvas.height - pad - y * scale };
}

function drawMap() {
  const canvas = document.getElementById('map');
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (!view.map) return;
  const t = transform(canvas);
  const [w, h] = view.map.size_m;
  // Walls.
  g.strokeStyle = '#333';
  g.lineWidth = 3;
  g.strokeRect(t.x(0), t.y(h), w * t.scale, h * t.scale);
  g.font = '12px sans-serif';
  g.fillStyle = '#666';
  g.fillText(`${fmt(w, 2)} m x ${fmt(h, 2)} m`, t.x(0), t.y(h) - 8);
  // LEDs.
  for (const led of view.map.leds) {
    g.beginPath();
    g.arc(t.x(led.x_m), t.y(led.y_m), 7, 0, 2 * Math.PI);
    g.fillStyle = '#fdd835';
    g.fill();
    g.strokeStyle = '#9e9d24';
    g.lineWidth = 1;
    g.stroke();
    g.fillStyle = '#555';
    g.fillText(led.id, t.x(led.x_m) + 9, t.y(led.y_m) + 4);
  }
  // Receivers: trail, 95 % ellipse, track position, last fix.
  for (const [id, r] of view.receivers) {
    const c = color(r.index);
    const rx = r.latest;
    const faded = !rx || rx.mark !== 'ok';
    g.globalAlpha = faded ? 0.4 : 1.0;
    if (r.trail.length > 1) {
      g.beginPath();
      g.moveTo(t.x(r.trail[0][0]), t.y(r.trail[0][1]));
      for (const [x, y] of r.trail) g.lineTo(t.x(x), t.y(y));
      g.strokeStyle = c;
      g.lineWidth = 1.5;
      g.stroke();
    }
    if (rx && rx.track && Number.isFinite(rx.track.x_m)) {
      const px = t.x(rx.track.x_m), py = t.y(rx.track.y_m);
      const e = rx.track.ellipse;
      if (e) {
        g.beginPath();
        // Canvas y points down: the angle from the x axis changes sign.
        g.ellipse(px, py, Math.max(1, ELLIPSE_K * e.a_m * t.scale), Math.max(1, ELLIPSE_K * e.b_m * t.scale),
                  -e.angle_rad, 0, 2 * Math.PI);
        g.strokeStyle = c;
        g.lineWidth = 1;
        g.stroke();
      }
      g.beginPath();
      g.arc(px, py, 5, 0, 2 * Math.PI);
      g.fillStyle = c;
      g.fill();
      g.fillStyle = '#000';
      g.fillText(rx.mark === 'ok' ? id : `${id} (${rx.mark.toUpperCase()})`, px + 8, py - 8);
    }
    if (rx && rx.fix && Number.isFinite(rx.fix.x_m)) {
      const fx = t.x(rx.fix.x_m), fy = t.y(rx.fix.y_m);
      g.beginPath();
      g.moveTo(fx - 4, fy); g.lineTo(fx + 4, fy);
      g.moveTo(fx, fy - 4); g.lineTo(fx, fy + 4);
      g.strokeStyle = c;
      g.stroke();
    }
    g.globalAlpha = 1.0;
  }
}

function cells(tr, n) {
  while (tr.children.length < n) tr.appendChild(document.createElement('td'));
  return tr.children;
}

function drawTable() {
  const body = document.querySelector('#receivers tbody');
  for (const row of Array.from(body.children)) if (!view.receivers.has(row.dataset.receiver)) row.remove();
  for (const [id, r] of view.receivers) {
    let tr = Array.from(body.children).find((row) => row.dataset.receiver === id);
    if (!tr) {
      tr = document.createElement('tr');
      tr.dataset.receiver = id;
      body.appendChild(tr);
    }
    const td = cells(tr, 8);
    const rx = r.latest;
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.style.background = color(r.index);
    td[0].replaceChildren(sw, document.createTextNode(id));
    td[1].textContent = rx && rx.track ? fmt(rx.track.x_m, 3) : '-';
    td[2].textContent = rx && rx.track ? fmt(rx.track.y_m, 3) : '-';
    td[3].textContent = rx && rx.fix ? fmt(rx.fix.hdop, 2) : '-';
    td[4].textContent = rx ? String(rx.fix_hz) : '-';
    td[5].textContent = rx ? String(rx.track_hz) : '-';
    td[6].textContent = rx && rx.frames_lost !== null ? String(rx.frames_lost) : '-';
    const mark = rx ? rx.mark : 'stale';
    td[7].textContent = mark === 'ok' ? (rx.track ? rx.track.status : 'ok') : mark.toUpperCase();
    td[7].className = `mark ${mark}`;
  }
}

function drawNoise() {
  const select = document.getElementById('noise-receiver');
  const ids = Object.keys(view.noise).sort();
  for (const id of ids) {
    if (!Array.from(select.options).some((o) => o.value === id)) {
      const o = document.createElement('option');
      o.value = id;
      o.textContent = id;
      select.appendChild(o);
    }
  }
  const id = select.value;
  const leds = view.noise[id] || {};
  const names = Object.keys(leds).sort();
  // uPlot shares one x axis: the union of every LED's taus, gaps where an LED has none.
  const taus = [...new Set(names.flatMap((n) => leds[n].curve.map((p) => p[0])))]
    .filter((x) => x > 0).sort((a, b) => a - b);
  const data = [taus];
  for (const n of names) {
    const at = new Map(leds[n].curve.map((p) => [p[0], p[1]]));
    data.push(taus.map((x) => (at.get(x) > 0 ? at.get(x) : null)));
  }
  for (const n of names) {
    const N = leds[n].ok ? leds[n].N : 0;  // no fit line for an estimate that failed
    data.push(taus.map((x) => (N > 0 ? N / Math.sqrt(x) : null)));
  }
  const key = `${id}|${names.join(',')}`;
  const host = document.getElementById('allan');
  if (key !== view.chartKey) {
    if (view.chart) view.chart.destroy();
    view.chart = null;
    view.chartKey = key;
    if (names.length > 0 && taus.length > 0 && typeof uPlot !== 'undefined') {
      const series = [{ label: 'tau [s]' }];
      names.forEach((n, i) => series.push({ label: n, stroke: color(i), width: 2, spanGaps: true }));
      names.forEach((n, i) => series.push({ label: `${n} fit`, stroke: color(i), dash: [6, 4], width: 1,
                                              points: { show: false } }));
      view.chart = new uPlot({
        width: 560, height: 320,
        scales: { x: { time: false, distr: 3 }, y: { distr: 3 } },
        // Powers of ten as 1e-4 etc.: the default decimals print small ones as 0.
        axes: [{ label: 'tau [s]', values: (u, v) => v.map(logTick) },
               { label: 'Allan deviation [RSS]', size: 70, values: (u, v) => v.map(logTick) }],
        series,
      }, data, host);
    }
  } else if (view.chart) {
    view.chart.setData(data);
  }
  const body = document.querySelector('#noise tbody');
  body.replaceChildren();
  for (const n of names) {
    const tr = document.createElement('tr');
    const td = cells(tr, 5);
    const e = leds[n];
    td[0].textContent = n;
    td[1].textContent = e.ok && Number.isFinite(e.sigma) ? e.sigma.toPrecision(3) : '-';
    td[2].textContent = e.ok && Number.isFinite(e.N) ? e.N.toPrecision(3) : '-';
    td[3].textContent = String(e.sample_count);
    td[4].textContent = e.ok ? 'ok' : e.message;
    body.appendChild(tr);
  }
}

function setStream(text, mark) {
  const el = document.getElementById('stream');
  el.textContent = text;
  el.className = `mark ${mark}`;
}

const events = new EventSource('events');
events.addEventListener('open', () => setStream('live', 'ok'));
events.addEventListener('error', () => setStream('reconnecting', 'disconnected'));
events.addEventListener('map', (e) => {
  // A (re)connection starts over: the first state carries every trail again.
  view.map = JSON.parse(e.data);
  view.receivers.clear();
  document.querySelector('#receivers tbody').replaceChildren();
  document.getElementById('room').textContent =
    `${view.map.name} (${view.map.leds.length} LEDs, frame ${view.map.frame_id})`;
  drawMap();
});
events.addEventListener('state', (e) => {
  applyState(JSON.parse(e.data));
  drawMap();
  drawTable();
  drawNoise();
});
document.getElementById('noise-receiver').addEventListener('change', drawNoise);
