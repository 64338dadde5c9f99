// Browser test of the live view: svnav-drive --sim --serve 127.0.0.1:0 in the background, the
// page in headless Chromium (Debian's, driven by playwright-core), frame and map updating, the
// control endpoint refusing a request without the token (403), Stop clicked with the token, and
// the run's summary.json recording the operator stop. Screenshots go to the output directory.
//
// node live_view_test.cjs --drive SVNAV_DRIVE --out DIR --modules NODE_MODULES [--chromium BIN]
'use strict';
const { spawn } = require('child_process');
const fs = require('fs');
const os = require('os');
const path = require('path');

const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].slice(2)] = process.argv[i + 1];
for (const k of ['drive', 'out', 'modules']) {
  if (!args[k]) { console.error('missing --' + k); process.exit(2); }
}
const { chromium } = require(path.join(args.modules, 'playwright-core'));
const chromiumBin = args.chromium || '/usr/bin/chromium';
const duration = 60;  // simulated seconds; Stop ends the run long before

let failures = 0, passes = 0;
function check(ok, what) {
  if (ok) { passes++; console.log('ok: ' + what); } else { failures++; console.log('FAILED: ' + what); }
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

  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'svnav-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumBin,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1240, height: 1000 },
  });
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

    // Stop with the token, through the page.
    await page.fill('#token', token);
    await page.click('#stop');
    await page.waitForFunction(() => /\/api\/stop: 200/.test(document.getElementById('control-result').textContent),
      null, { timeout: 10000 });
    check(true, 'Stop with the token answered 200');
    try {
      await page.waitForFunction(() => /ended|held/.test(document.getElementById('run-state').textContent),
        null, { timeout: 5000 });
      await page.screenshot({ path: path.join(args.out, 'live_view_stopped.png') });
    } catch (e) { /* the process may already be gone: the summary below decides */ }
    check(pageErrors.length === 0, 'no JavaScript errors on the page' + (pageErrors.length ? ': ' + pageErrors : ''));
  } finally {
    await context.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }

  const timer = setTimeout(() => drive.kill('SIGTERM'), 30000);
  const code = await exited;
  clearTimeout(timer);
  check(code === 0, 'svnav-drive exited with 0 (' + code + ')');
  const summary = JSON.parse(fs.readFileSync(path.join(runDir, 'summary.json'), 'utf8'));
  check(summary.end === 'stop_requested', 'summary.json: end ' + summary.end);
  check(summary.live_view && summary.live_view.operator_stops === 1 &&
    summary.live_view.stop_source === 'live view', 'summary.json records the operator stop: ' +
    JSON.stringify(summary.live_view && { stops: summary.live_view.operator_stops, source: summary.live_view.stop_source }));
  check(summary.live_view.forbidden >= 3, 'summary.json counts the refused control requests (' + summary.live_view.forbidden + ')');
  check(summary.elapsed_s < duration - 1, 'the run ended early on Stop (' + summary.elapsed_s + ' of ' + duration + ' s)');
  check(JSON.parse(stdout).end === 'stop_requested', 'the stdout summary agrees');
}

main().catch((e) => { failures++; console.log('FAILED: ' + (e && e.stack || e)); })
  .finally(() => {
    console.log(passes + ' passed, ' + failures + ' failed');
    process.exit(failures ? 1 : 0);
  });
