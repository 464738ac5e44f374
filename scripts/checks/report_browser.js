#!/usr/bin/env node
// Opens a report page in headless Chromium through the DevTools protocol (over
// --remote-debugging-pipe, node built-ins only) and checks what a person would see:
//   - no console errors, no uncaught exceptions, no error log entries (failed loads included);
//   - no request leaves the page (only data: and file: URLs are fetched);
//   - every <img> has decoded (naturalWidth > 0) and every section is there;
// then saves a viewport screenshot for the blank-picture check.
//
// Usage: node report_browser.js REPORT.html SHOT.png [WIDTH HEIGHT]
'use strict';

const { spawn } = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const { pathToFileURL } = require('node:url');

const [page, shot, width = '1200', height = '1600'] = process.argv.slice(2);
if (!page || !shot) {
  console.error('usage: report_browser.js REPORT.html SHOT.png [WIDTH HEIGHT]');
  process.exit(2);
}
const chromium = process.env.CHROMIUM || 'chromium';
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'softshadow-chromium-'));
const browser = spawn(
  chromium,
  [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--hide-scrollbars', '--host-resolver-rules=MAP * ~NOTFOUND', `--user-data-dir=${profile}`,
    '--remote-debugging-pipe', 'about:blank',
  ],
  { stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] },
);
let browserLog = '';
browser.stderr.on('data', (d) => { browserLog += d; });

const problems = [];
let nextId = 1;
const pending = new Map();
const listeners = [];
let buffer = Buffer.alloc(0);

// The pipe carries NUL-terminated JSON messages: we write to fd 3, Chromium writes to fd 4.
browser.stdio[4].on('data', (chunk) => {
  buffer = Buffer.concat([buffer, chunk]);
  let end;
  while ((end = buffer.indexOf(0)) >= 0) {
    const msg = JSON.parse(buffer.subarray(0, end).toString('utf8'));
    buffer = buffer.subarray(end + 1);
    if (msg.id !== undefined && pending.has(msg.id)) {
      const { resolve, reject, method } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.error) reject(new Error(`${method}: ${msg.error.message}`));
      else resolve(msg.result);
    } else if (msg.method) {
      for (const l of listeners) l(msg);
    }
  }
});

function send(method, params = {}, sessionId) {
  const id = nextId++;
  const message = { id, method, params };
  if (sessionId) message.sessionId = sessionId;
  browser.stdio[3].write(JSON.stringify(message) + '\0');
  return new Promise((resolve, reject) => pending.set(id, { resolve, reject, method }));
}

function waitFor(method) {
  return new Promise((resolve) => {
    const l = (msg) => {
      if (msg.method === method) {
        listeners.splice(listeners.indexOf(l), 1);
        resolve(msg.params);
      }
    };
    listeners.push(l);
  });
}

listeners.push((msg) => {
  const p = msg.params || {};
  if (msg.method === 'Runtime.consoleAPICalled' && ['error', 'assert'].includes(p.type)) {
    problems.push(`console.${p.type}: ${(p.args || []).map((a) => a.value ?? a.description).join(' ')}`);
  } else if (msg.method === 'Runtime.exceptionThrown') {
    problems.push(`uncaught exception: ${p.exceptionDetails.exception?.description ?? p.exceptionDetails.text}`);
  } else if (msg.method === 'Log.entryAdded' && p.entry.level === 'error') {
    problems.push(`console error (${p.entry.source}): ${p.entry.text} ${p.entry.url ?? ''}`.trim());
  } else if (msg.method === 'Network.requestWillBeSent') {
    const url = p.request.url;
    if (!url.startsWith('data:') && !url.startsWith('file:')) problems.push(`network request: ${url}`);
  } else if (msg.method === 'Network.loadingFailed') {
    problems.push(`failed to load a resource: ${p.errorText}`);
  }
});

async function main() {
  const { targetInfos } = await send('Target.getTargets');
  const pageTarget = targetInfos.find((t) => t.type === 'page');
  const { sessionId } = await send('Target.attachToTarget', { targetId: pageTarget.targetId, flatten: true });
  for (const domain of ['Page', 'Runtime', 'Log', 'Network']) await send(`${domain}.enable`, {}, sessionId);
  await send('Emulation.setDeviceMetricsOverride',
    { width: Number(width), height: Number(height), deviceScaleFactor: 1, mobile: false }, sessionId);
  const loaded = waitFor('Page.loadEventFired');
  const nav = await send('Page.navigate', { url: pathToFileURL(path.resolve(page)).href }, sessionId);
  if (nav.errorText) throw new Error(`cannot open ${page}: ${nav.errorText}`);
  await loaded;
  // Give late console messages and image decoding a moment.
  await new Promise((r) => setTimeout(r, 300));
  const { result } = await send('Runtime.evaluate', {
    returnByValue: true,
    awaitPromise: true,
    expression: `(async () => {
      await Promise.all(Array.from(document.images).map((i) => i.decode().catch(() => {})));
      return {
        images: Array.from(document.images).map((i) => ({ alt: i.alt, w: i.naturalWidth, shown: i.width })),
        charts: document.querySelectorAll('svg.chart polyline').length,
        sections: Array.from(document.querySelectorAll('section')).map((s) => s.id),
        title: document.title,
      };
    })()`,
  }, sessionId);
  const info = result.value;
  for (const img of info.images) {
    if (!(img.w > 0)) problems.push(`image "${img.alt}" did not render`);
  }
  const want = ['shadow', 'cumulative', 'layers', 'convergence', 'metrics', 'fabrication', 'files'];
  for (const id of want) if (!info.sections.includes(id)) problems.push(`section #${id} missing`);
  const shotData = await send('Page.captureScreenshot', { format: 'png' }, sessionId);
  fs.writeFileSync(shot, Buffer.from(shotData.data, 'base64'));
  console.log(`report_browser: "${info.title}": ${info.images.length} images, ${info.charts} chart lines, ` +
    `${info.sections.length} sections; screenshot ${shot}`);
  await send('Browser.close').catch(() => {});
}

const timer = setTimeout(() => {
  problems.push('timed out after 60 s');
  finish();
}, 60000);

let finishing = false;
function finish() {
  if (finishing) return;
  finishing = true;
  clearTimeout(timer);
  for (const p of problems) console.error(`report_browser: ${p}`);
  const code = problems.length ? 1 : 0;
  // Remove the profile only once Chromium has stopped writing into it.
  const done = () => {
    try { fs.rmSync(profile, { recursive: true, force: true, maxRetries: 3 }); } catch (_) { /* tmp */ }
    process.exit(code);
  };
  if (browser.exitCode !== null || browser.signalCode !== null) done();
  else {
    browser.once('exit', done);
    browser.kill();
  }
}

browser.on('error', (e) => { problems.push(`cannot start ${chromium}: ${e.message}`); finish(); });
browser.on('exit', (code) => {
  if (pending.size && !finishing) {
    problems.push(`chromium exited (${code}) before answering: ${browserLog.slice(-500)}`);
    finish();
  }
});
main().then(finish, (e) => { problems.push(e.message); finish(); });
