// svnav live view page: status over Server-Sent Events, the decision view as JPEG, the map on a
// canvas from /api/map, Stop / Resume / goal with the token (from the field or #token=...).
'use strict';
const $ = (id) => document.getElementById(id);
const state = {
  frameVersion: -1, frameLoading: false, frameUpdates: 0,
  mapEpoch: 0, points: [], pose: null, truePose: null, goal: null, mapUpdates: 0,
  mapLoading: false, mapVersion: -1, recording: null, seeking: false, path: [], grid: null, gridImage: null,
};
const hash = new URLSearchParams(location.hash.slice(1));
if (hash.get('token')) $('token').value = hash.get('token');

function fmt(v, digits) { return v === null || v === undefined ? '-' : Number(v).toFixed(digits); }
function mm(v) { return v === null ? 'no echo' : v + ' mm'; }

function showStatus(s) {
  $('s-decision').textContent = s.action + ' (' + (s.held ? 'operator stop: ' + s.hold_reason :
    s.reason) + ')' + (s.source && s.source !== 'reactive' ? ', by ' + s.source : '') +
    (s.reduced_speed ? ', reduced speed' : '');
  $('s-goal').textContent = s.goal ? 'goal (' + fmt(s.goal.x_m, 2) + ', ' + fmt(s.goal.y_m, 2) +
    ') m, ' + s.nav_status + ', ' + s.counters.path_frames + ' path frames' : 'none (reactive)';
  $('s-vision').textContent = s.vision;
  $('s-view').textContent = 'L ' + fmt(s.view.left, 2) + (s.unknown.left ? ' (blind)' : '') +
    ', R ' + fmt(s.view.right, 2) + (s.unknown.right ? ' (blind)' : '');
  $('s-sonar').textContent = s.sonar_mm.map(mm).join(' / ');
  $('s-cliff').textContent = (s.cliff.left ? 'DROP' : 'floor') + ' / ' +
    (s.cliff.right ? 'DROP' : 'floor') + (s.estop_active ? ', E-STOP' : '');
  $('s-odometry').textContent = 'x ' + fmt(s.pose.x_m, 2) + ' m, y ' + fmt(s.pose.y_m, 2) +
    ' m, ' + fmt(s.pose.theta_deg, 0) + ' deg, ' + fmt(s.odometry_distance_m, 2) + ' m driven';
  const l = s.latency_ms;
  $('s-latency').textContent = l.window === 0 ? 'not recorded' : 'last ' + fmt(l.last, 1) +
    ', p50 ' + fmt(l.p50, 1) + ', p90 ' + fmt(l.p90, 1) + ', p99 ' + fmt(l.p99, 1) +
    ' ms (last ' + l.window + ' frames)';
  $('s-link').textContent = s.link + ', ' + s.counters.commands_sent + ' commands, ' +
    s.counters.link_down_events + ' link drops';
  const c = s.counters;
  $('s-recoveries').textContent = c.escapes + ' escapes, ' + c.recovery_frames +
    ' recovery frames, ' + c.estops + ' e-stops, ' +
    c.cliff_events + ' cliffs, ' + c.watchdog_stops + ' watchdog, ' + c.unknown_view_frames +
    ' blind frames';
  $('s-sim').textContent = s.sim ? (s.sim.distance_m >= 0 ? fmt(s.sim.distance_m, 2) +
    ' m true, ' : '') + s.sim.collisions +
    ' collisions, ' + s.sim.falls + ' falls' : 'not simulated';
  $('s-time').textContent = 't ' + fmt(s.t_s, 1) + ' s, frame ' + s.sequence + ', ' + s.frames +
    ' frames';
  $('frame-info').textContent = 'frame ' + s.sequence;
  const rs = $('run-state');
  rs.textContent = s.recording ? 'recorded' : s.run_ended ? 'run ended' : (s.held ? 'held' : 'driving');
  rs.className = 'badge' + (s.run_ended ? ' ended' : (s.held ? ' held' : ''));
  if (s.recording) showRecording(s.recording);
}

function showRecording(r) {
  if (!state.recording) {
    state.recording = r;
    $('mode').textContent = 'recorded run';
    $('slider-row').hidden = false;
    $('slider').max = Math.max(0, r.frames - 1);
    $('controls').hidden = true;
    $('map-hint').hidden = true;
  }
  if (!state.seeking) $('slider').value = r.index;
  $('slider-label').textContent = (r.index + 1) + ' / ' + r.frames;
}

function loadFrame(version) {
  if (state.frameLoading || version === state.frameVersion) return;
  state.frameLoading = true;
  const img = new Image();
  img.onload = () => {
    $('frame').src = img.src;
    state.frameVersion = version;
    state.frameUpdates += 1;
    $('frame-updates').textContent = state.frameUpdates;
    state.frameLoading = false;
  };
  img.onerror = () => { state.frameLoading = false; };
  img.src = '/api/frame.jpg?v=' + version;
}

function loadMap(version) {
  if (state.mapLoading || version === state.mapVersion) return;
  state.mapLoading = true;
  fetch('/api/map?since=' + state.points.length + '&epoch=' + state.mapEpoch)
    .then((r) => r.json())
    .then((m) => {
      if (m.epoch !== state.mapEpoch || m.from === 0) state.points = [];
      state.mapEpoch = m.epoch;
      state.points.push(...m.points);
      state.pose = m.pose; state.truePose = m.true_pose; state.goal = m.goal;
      state.path = m.path || [];
      if (m.grid && (!state.grid || m.grid.version !== state.grid.version)) {
        const img = new Image();
        img.onload = () => { state.gridImage = img; drawMap(); };
        img.src = '/api/grid.png?v=' + m.grid.version;
      }
      state.grid = m.grid;
      drawMap();
      state.mapVersion = version;
      state.mapUpdates += 1;
      $('map-updates').textContent = state.mapUpdates;
      $('map-info').textContent = state.points.length + ' trajectory points';
    })
    .catch(() => {})
    .finally(() => { state.mapLoading = false; });
}

let view = null;  // world -> canvas transform of the last drawing
function drawMap() {
  const cv = $('map'), g = cv.getContext('2d');
  const all = state.points.slice();
  if (state.pose) all.push([state.pose[0], state.pose[1]]);
  if (state.truePose) all.push([state.truePose[0], state.truePose[1]]);
  if (state.goal) all.push(state.goal);
  if (state.grid && state.gridImage) {
    const gr = state.grid, o = gr.origin_m;
    all.push(o, [o[0] + gr.cols * gr.resolution_m, o[1] + gr.rows * gr.resolution_m]);
  }
  let x0 = -1, x1 = 1, y0 = -1, y1 = 1;
  if (all.length) {
    x0 = Math.min(...all.map((p) => p[0])) - 1; x1 = Math.max(...all.map((p) => p[0])) + 1;
    y0 = Math.min(...all.map((p) => p[1])) - 1; y1 = Math.max(...all.map((p) => p[1])) + 1;
  }
  const grow = (a, b) => { const m = Math.max(0, 6 - (b - a)) / 2; return [a - m, b + m]; };
  [x0, x1] = grow(x0, x1); [y0, y1] = grow(y0, y1);  // at least 6 m across
  const scale = Math.min(cv.width / (x1 - x0), cv.height / (y1 - y0));
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  view = { scale, cx, cy };
  const px = (p) => [cv.width / 2 + (p[0] - cx) * scale, cv.height / 2 - (p[1] - cy) * scale];
  g.fillStyle = '#0b0d10'; g.fillRect(0, 0, cv.width, cv.height);
  g.strokeStyle = '#22282f'; g.lineWidth = 1;  // 1 m grid
  for (let x = Math.floor(x0); x <= x1; x++) {
    const a = px([x, y0]), b = px([x, y1]);
    g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
  }
  for (let y = Math.floor(y0); y <= y1; y++) {
    const a = px([x0, y]), b = px([x1, y]);
    g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
  }
  if (state.grid && state.gridImage) {  // the online occupancy grid under everything else
    const gr = state.grid, o = gr.origin_m, size = gr.resolution_m * scale;
    const tl = px([o[0], o[1] + gr.rows * gr.resolution_m]);
    g.imageSmoothingEnabled = false;
    g.drawImage(state.gridImage, tl[0], tl[1], gr.cols * size, gr.rows * size);
  }
  if (state.path && state.path.length > 1) {
    g.strokeStyle = '#66bb6a'; g.lineWidth = 2; g.setLineDash([6, 4]); g.beginPath();
    state.path.forEach((p, i) => { const q = px(p); if (i) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); });
    g.stroke(); g.setLineDash([]);
  }
  if (state.points.length > 1) {
    g.strokeStyle = '#4fc3f7'; g.lineWidth = 2; g.beginPath();
    state.points.forEach((p, i) => { const q = px(p); if (i) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); });
    g.stroke();
  }
  const robot = (pose, colour, fill) => {
    const c = px(pose), t = pose[2], r = 10;
    g.beginPath();
    g.moveTo(c[0] + r * Math.cos(t), c[1] - r * Math.sin(t));
    g.lineTo(c[0] + r * Math.cos(t + 2.5), c[1] - r * Math.sin(t + 2.5));
    g.lineTo(c[0] + r * Math.cos(t - 2.5), c[1] - r * Math.sin(t - 2.5));
    g.closePath();
    g.strokeStyle = colour; g.lineWidth = 2; g.stroke();
    if (fill) { g.fillStyle = colour; g.fill(); }
  };
  if (state.truePose) robot(state.truePose, '#9e9e9e', false);
  if (state.pose) robot(state.pose, '#ffeb3b', true);
  if (state.goal) {
    const c = px(state.goal);
    g.strokeStyle = '#66bb6a'; g.lineWidth = 3;
    g.beginPath(); g.arc(c[0], c[1], 8, 0, 2 * Math.PI); g.stroke();
  }
  g.fillStyle = '#9aa'; g.font = '12px sans-serif';
  g.fillText('1 m grid; yellow: pose' + (state.truePose ? ', grey: true pose' : '') +
    (state.goal ? ', green: goal, plan' : '') + (state.gridImage ? ', red: occupied' : ''), 8, cv.height - 8);
}

function control(path, body) {
  const token = $('token').value.trim();
  return fetch(path, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Svnav-Token': token },
    body: JSON.stringify(body || {}),
  }).then((r) => r.json().then((j) => {
    $('control-result').textContent = path + ': ' + r.status + (j.error ? ' ' + j.error : ' ok');
    $('control-result').className = r.ok ? '' : 'warn';
  })).catch((e) => { $('control-result').textContent = path + ': ' + e; });
}
$('stop').addEventListener('click', () => control('/api/stop'));
$('resume').addEventListener('click', () => control('/api/resume'));
$('map').addEventListener('click', (ev) => {
  if (!view || state.recording) return;
  const cv = $('map'), rect = cv.getBoundingClientRect();
  const x = (ev.clientX - rect.left) * cv.width / rect.width;
  const y = (ev.clientY - rect.top) * cv.height / rect.height;
  const wx = view.cx + (x - cv.width / 2) / view.scale, wy = view.cy - (y - cv.height / 2) / view.scale;
  control('/api/goal', { x_m: Math.round(wx * 100) / 100, y_m: Math.round(wy * 100) / 100 });
});
let seekTimer = null;
$('slider').addEventListener('input', () => {
  state.seeking = true;
  clearTimeout(seekTimer);
  seekTimer = setTimeout(() => {
    fetch('/api/seek', { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ index: Number($('slider').value) }) })
      .finally(() => { state.seeking = false; });
  }, 60);
});

function connect() {
  const es = new EventSource('/api/events');
  es.addEventListener('open', () => { $('connection').textContent = 'connected'; $('connection').className = 'badge'; });
  es.addEventListener('error', () => { $('connection').textContent = 'disconnected'; $('connection').className = 'badge off'; });
  es.addEventListener('status', (ev) => {
    const s = JSON.parse(ev.data);
    showStatus(s);
    loadFrame(s.version);
    loadMap(s.version);
  });
}
drawMap();
connect();
