// Browser test of the live view: svnav-drive --sim --serve 127.0.0.1:0 in the background, the
// page in headless Chromium (Debian's, driven by playwright-core), frame and map updating, the
// control endpoint refusing a request without the token (403), Stop clicked with the token (the
// robot holds), Resume, a goal set by a click on the map, and the run's summary.json recording
// the operator stop. Screenshots go to the output directory.
//
// Then svnav-view over the run's log: the slider moves the decision view to another frame.
//
// node live_view_test.cjs --drive SVNAV_DRIVE --view SVNAV_VIEW --out DIR --modules NODE_MODULES
//      [--chromium BIN]
'use strict';
const { spawn } = require('child_process');
const fs = require('fs');
const path = require('path');

const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].slice(2)] = process.argv[i + 1];
for (const k of ['drive', 'view', 'out', 'modules']) {
  if (!args[k]) { console.error('missing --' + k); process.exit(2); }
}
const chromium = require('./chromium.cjs');
const chromiumBin = args.chromium || '/usr/bin/chromium';
const duration = 60;  // simulated seconds; Stop ends the run long before

let failures = 0, passes = 0;
function check(ok, what) {
  if (ok) { passes++; console.log('ok: ' + what); } else { failures++; console.log('FAILED: ' + what); }
}

const launch = () => chromium.launch(args.modules, chromiumBin);

// svnav-view over the recorded run: the slider shows another frame.
async function recorded(runDir) {
  const view = spawn(args.view, [runDir, '--serve', '127.0.0.1:0', '--serve-for', '40'],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  let stderr = '';
  const exited = new Promise((resolve) => view.on('exit', (code) => resolve(code)));
  const url = await new Promise((resolve, reject) => {
    view.stderr.on('data', (d) => {
      stderr += d;
      const m = /frames of .* at (http:\/\/127\.0\.0\.1:\d+\/)/.exec(stderr);
      if (m) resolve(m[1]);
    });
    view.on('exit', () => reject(new Error('svnav-view exited before serving:\n' + stderr)));
  });
  const { context, close } = await launch();
  try {
    const page = context.pages()[0] || await context.newPage();
    await page.goto(url);
    await page.waitForFunction(() => Number(document.getElementById('frame-updates').textContent) >= 1 &&
      !document.getElementById('slider-row').hidden, null, { timeout: 20000 });
    const first = await page.textContent('#s-time');
    const max = Number(await page.getAttribute('#slider', 'max'));
    check(max >= 5, 'svnav-view: the slider spans the recorded frames (' + (max + 1) + ')');
    await page.fill('#slider', String(Math.floor(max / 2)));  // sets the value, fires input
    await page.waitForFunction((f) => document.getElementById('s-time').textContent !== f &&
      Number(document.getElementById('frame-updates').textContent) >= 2, first, { timeout: 10000 });
    const label = await page.textContent('#slider-label');
    check(label.startsWith(String(Math.floor(max / 2) + 1) + ' /'),
      'svnav-view: the slider moved the view to frame ' + label);
    check(await page.isHidden('#controls'), 'svnav-view: no controls over a recording');
    await page.screenshot({ path: path.join(args.out, 'view_recorded.png') });
  } finally {
    await close();
    view.kill('SIGTERM');
  }
  check(await exited === 0, 'svnav-view ended cleanly on SIGTERM');
}

async function main() {
  fs.rmSync(args.out, { recursive: true, force: true });
  fs.mkdirSync(args.out, { recursive: true });
  const runDir = path.join(args.out, 'run');
  const drive = spawn(args.drive, ['--sim', 'office', '--serve', '127.0.0.1:0', '--duration',
    String(duration), '--log', runDir, '--status-period', '5'], { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '', stdout = '';
  drive.stdout.on('data', (d) => { stdout += d; });
  const exited = new Promise((resolve) => drive.on('exit', (code) => resolve(code)));
  const served = new Promise((resolve, reject) => {
    drive.stderr.on('data', (d) => {
      stderr += d;
      const m = /live view at (http:\/\/127\.0\.0\.1:\d+\/) \(control token ([0-9a-f]+);/.exec(stderr);
      if (m) resolve({ url: m[1], token: m[2] });
    });
    drive.on('exit', () => reject(new Error('svnav-drive exited before serving:\n' + stderr)));
  });
  const { url, token } = await served;
  check(!/0\.0\.0\.0/.test(url), 'binds the loopback address by default: ' + url);

  const { context, close } = await launch();
  try {
    const page = context.pages()[0] || await context.newPage();
    const pageErrors = [];
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(url);
    await page.waitForFunction(() =>
      Number(document.getElementById('frame-updates').textContent) >= 2 &&
      Number(document.getElementById('map-updates').textContent) >= 2, null, { timeout: 30000 });
    const counts = await page.evaluate(() => [document.getElementById('frame-updates').textContent,
      document.getElementById('map-updates').textContent,
      document.getElementById('frame').naturalWidth]);
    check(Number(counts[0]) >= 2 && Number(counts[1]) >= 2,
      'the frame and the map updated at least twice (' + counts[0] + ', ' + counts[1] + ')');
    check(counts[2] === 640, 'the decision view is a 640 px wide image (' + counts[2] + ')');
    const decision = await page.textContent('#s-decision');
    check(/^(FORWARD|TURN_LEFT|TURN_RIGHT|TURN_90_LEFT|TURN_90_RIGHT|STOP) \(/.test(decision),
      'the status shows a decision: ' + decision);
    await page.screenshot({ path: path.join(args.out, 'live_view.png') });

    // Control endpoints without the token, and with a wrong one: 403, and the run goes on.
    const statuses = await page.evaluate(async () => {
      const a = await fetch('/api/stop', { method: 'POST', body: '{}' });
      const b = await fetch('/api/stop', { method: 'POST', body: '{}', headers: { 'X-Svnav-Token': 'wrong-token-123' } });
      const c = await fetch('/api/goal', { method: 'POST', body: '{"x_m":1,"y_m":1}' });
      return [a.status, b.status, c.status];
    });
    check(statuses.every((s) => s === 403), 'stop/goal without or with a wrong token: 403 (' + statuses + ')');
    const stillRunning = await page.evaluate(async () => (await (await fetch('/api/status')).json()).run_ended);
    check(stillRunning === false, 'the refused requests did not stop the run');

    // Stop with the token, through the page: the robot holds (the simulated robot stops moving).
    await page.fill('#token', token);
    await page.click('#stop');
    await page.waitForFunction(() => /\/api\/stop: 200/.test(document.getElementById('control-result').textContent),
      null, { timeout: 10000 });
    await page.waitForFunction(() => document.getElementById('run-state').textContent === 'held',
      null, { timeout: 10000 });
    const status = async () => page.evaluate(async () => (await fetch('/api/status')).json());
    const until = async (pred, what, timeoutMs) => {  // polls /api/status until pred holds
      const end = Date.now() + timeoutMs;
      for (;;) {
        const j = await status();
        if (pred(j)) return j;
        if (Date.now() > end) throw new Error('timed out waiting for ' + what + ': ' + JSON.stringify(j));
        await page.waitForTimeout(100);
      }
    };
    // The frame in flight when Stop arrived was decided before it; the next ones are STOP.
    let s = await until((j) => j.source === 'operator', 'an operator-held frame', 10000);
    check(s.held && s.action === 'STOP' && s.source === 'operator' && s.hold_reason === 'live view',
      'Stop: the status shows the operator hold (' + s.action + ', ' + s.source + ', ' + s.hold_reason + ')');
    await page.waitForTimeout(700);  // the robot comes to rest
    const d0 = (await status()).sim.distance_m;
    const f0 = (await status()).frames;
    s = await until((j) => j.frames >= f0 + 10, '10 more frames', 20000);
    check(s.held && s.source === 'operator', 'still held 10 frames later');
    check(s.sim.distance_m - d0 < 0.01, 'held: the simulated robot does not move over 10 frames (' +
      (s.sim.distance_m - d0).toFixed(4) + ' m)');
    await page.screenshot({ path: path.join(args.out, 'live_view_stopped.png') });

    // Resume, then a goal by a click on the map.
    await page.click('#resume');
    await page.waitForFunction(() => document.getElementById('run-state').textContent === 'driving',
      null, { timeout: 10000 });
    check(true, 'Resume: the run drives again');
    const box = await page.locator('#map').boundingBox();
    await page.mouse.click(box.x + box.width * 0.7, box.y + box.height * 0.5);
    await page.waitForFunction(() => /^goal \(/.test(document.getElementById('s-goal').textContent),
      null, { timeout: 10000 });
    check(true, 'a click on the map set a goal: ' + await page.textContent('#s-goal'));
    await page.waitForFunction(() => /following|reached|recovering|unreachable|failed/.test(
      document.getElementById('s-goal').textContent), null, { timeout: 10000 }).catch(() => {});
    await page.waitForTimeout(1500);  // a few map updates with the plan and the online grid
    await page.screenshot({ path: path.join(args.out, 'live_view_goal.png') });
    check(pageErrors.length === 0, 'no JavaScript errors on the page' + (pageErrors.length ? ': ' + pageErrors : ''));
  } finally {
    await close();
  }

  drive.kill('SIGTERM');  // the run goes on after a resume: end it as Ctrl-C would
  const code = await exited;
  check(code === 0, 'svnav-drive exited with 0 (' + code + ')');
  const summary = JSON.parse(fs.readFileSync(path.join(runDir, 'summary.json'), 'utf8'));
  const lv = summary.live_view || {};
  check(summary.end === 'stop_requested', 'summary.json: end ' + summary.end + ' (SIGTERM)');
  check(lv.stop_requests === 1 && lv.resume_requests === 1 && lv.goal_requests === 1,
    'summary.json counts one stop, one resume and one goal request (' + [lv.stop_requests,
      lv.resume_requests, lv.goal_requests] + ')');
  check(lv.operator_stops === 1 && lv.operator_hold_frames >= 10 && lv.last_hold_reason === 'live view',
    'summary.json records the operator stop: ' + lv.operator_stops + ' hold, ' +
    lv.operator_hold_frames + ' frames held, reason ' + lv.last_hold_reason);
  check(lv.forbidden >= 3, 'summary.json counts the refused control requests (' + lv.forbidden + ')');
  check(JSON.parse(stdout).live_view.operator_stops === 1, 'the stdout summary agrees');
  await recorded(runDir);
}

main().catch((e) => { failures++; console.log('FAILED: ' + (e && e.stack || e)); })
  .finally(() => {
    console.log(passes + ' passed, ' + failures + ' failed');
    process.exit(failures ? 1 : 0);
  });
