// shapeparam studio: the page.  The server holds the state; the page shows it and sends actions.
//
// window.studio exposes the view and the last state for scripted checks (the browser tests).

import { Channel, decodeFloats } from '/static/channel.js';
import { View } from '/static/view.js';

const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get('token') || '';
const channel = new Channel(token);
const view = new View($('canvas'));
const app = {
  view, channel, state: null, pending: 0, lastReply: null, errors: [],
  drag: null, latest: null, inflight: false,
};
window.studio = app;

// ------------------------------------------------------------------ errors next to the culprit
function clearErrors() {
  for (const el of document.querySelectorAll('[data-error-for]')) el.textContent = '';
}

function showError(msg) {
  app.errors.push(msg);
  const culprit = msg.culprit || '*';
  let target = null;
  for (const el of document.querySelectorAll('[data-error-for]')) {
    const keys = el.dataset.errorFor.split(' ');
    if (keys.includes(culprit)) { target = el; break; }
  }
  (target || $('general-error')).textContent = msg.message;
}

// ------------------------------------------------------------------ talking to the server
async function act(action) {
  app.pending++;
  try {
    const sent = performance.now();
    const reply = await channel.send(action);
    app.wireMs = performance.now() - sent;
    app.lastReply = reply;
    if (reply.kind === 'error') { showError(reply); return reply; }
    if (reply.kind === 'cancelled') { $('message').textContent = reply.message; return reply; }
    clearErrors();
    if (reply.kind === 'state') applyState(reply);
    else if (reply.kind === 'update') applyUpdate(reply);
    else if (reply.kind === 'saved' || reply.kind === 'exported') $('message').textContent = `${reply.kind} ${reply.path}`;
    return reply;
  } finally {
    app.pending--;
    $('progress').hidden = true;
  }
}

channel.onProgress = (msg) => {
  if (msg.kind === 'progress') {
    $('progress').hidden = false;
    $('elapsed').textContent = `${msg.elapsed.toFixed(1)} s`;
  }
};
channel.onClose = () => showError({ message: 'the connection to the studio server is closed', culprit: '*' });
$('cancel').onclick = () => channel.cancel();

// ------------------------------------------------------------------ state -> page
function applyState(state) {
  app.state = state;
  const baseline = decodeFloats(state.baseline);
  app.baseline = baseline;
  view.setGeometry(state, baseline);
  $('title').textContent = `shapeparam studio — ${state.name || 'case'}`;
  fillOptions(state);
  fillPalette(state);
  fillComponents(state);
  if (state.dim === 2) $('export-name').value = $('export-name').value.replace(/\.(stl|obj|vtu)$/, '.dat');
  applyUpdate(state);
}

function applyUpdate(update) {
  const t = [performance.now()];
  const mark = () => t.push(performance.now());
  Object.assign(app.state, update, { kind: app.state.kind });
  view.setPoints(decodeFloats(update.points)); mark();
  view.setLattice(update.lattice ? { ...update.lattice, points: decodeFloats(update.lattice.points) } : null); mark();
  const colour = update.colour;
  view.setColour(colour ? decodeFloats(colour.values) : null, colour ? colour.max : 0);
  view.groups.lattice.visible = $('show-lattice').checked;
  view.groups.ghost.visible = $('show-ghost').checked;
  view.setMarkers(update.parameters); mark();
  fillParameters(update.parameters); mark();
  fillColourChoices(update.parameters);
  $('undo').disabled = !update.can_undo;
  $('redo').disabled = !update.can_redo;
  $('stat-energy').textContent = `energy ${update.energy.toExponential(3)}`;
  $('stat-residual').textContent = `max residual ${update.max_residual.toExponential(1)}`
    + (update.converged ? '' : ' (not converged)');
  if (update.solve_ms !== undefined) $('stat-time').textContent = `solve ${update.solve_ms.toFixed(1)} ms`;
  mark();
  view.render(); mark();
  const names = ['points', 'lattice', 'markers', 'parameters', 'status', 'render'];
  app.timings = Object.fromEntries(names.map((n, i) => [n, t[i + 1] - t[i]]));
}

function fillOptions(state) {
  const dsel = $('deformer'), esel = $('energy');
  dsel.innerHTML = state.deformers.map((d) => `<option>${d}</option>`).join('');
  esel.innerHTML = state.energies.map((e) => `<option>${e}</option>`).join('');
  const deformer = state.options.deformer || { name: 'lattice' };
  const energy = state.options.energy || { name: 'least-squares' };
  dsel.value = deformer.name || 'lattice';
  esel.value = energy.name || 'least-squares';
  $('lattice-shape').value = Array.isArray(deformer.shape) ? deformer.shape.join(',') : (deformer.shape ?? '');
}

$('apply-options').onclick = () => {
  const current = app.state.options.deformer || {};
  const name = $('deformer').value;
  const deformer = name === (current.name || 'lattice') ? { ...current } : { name };
  deformer.name = name;
  const shape = $('lattice-shape').value.trim();
  if (shape && name === 'lattice') deformer.shape = shape.split(',').map((s) => parseInt(s, 10));
  const energy = { ...(app.state.options.energy || {}) };
  if ($('energy').value !== energy.name) { for (const k of Object.keys(energy)) delete energy[k]; }
  energy.name = $('energy').value;
  act({ action: 'set_options', deformer, energy });
};

function fillComponents(state) {
  const comps = state.dim === 2 ? ['x', 'y'] : ['x', 'y', 'z'];
  $('pilot-components').innerHTML = comps.map((c) => `<label><input type="checkbox" data-comp="${c}" checked>${c}</label>`).join('');
}

// ------------------------------------------------------------------ palette
function fillPalette(state) {
  const sel = $('kind');
  const keep = sel.value;
  sel.innerHTML = state.palette.filter((k) => k.available)
    .map((k) => `<option value="${k.kind}">${k.kind}${k.origin && k.origin !== 'shapeparam' ? ` [${k.origin}]` : ''}</option>`).join('');
  sel.value = keep || 'pilot-point';
  showKind();
}

function kindInfo() { return app.state.palette.find((k) => k.kind === $('kind').value); }

function showKind() {
  const k = kindInfo();
  if (!k) return;
  $('kind-help').textContent = k.description + (k.linear ? '' : ' (nonlinear)');
  $('kind-args').innerHTML = k.args.map((a) => {
    const vert = a in k.vertex_args;
    return `<div class="row"><label>${a} <input data-arg="${a}" size="18" placeholder="${vert ? 'selected vertices' : 'value (JSON)'}"></label>`
      + (vert ? ` <button data-fill="${a}">use selected</button>` : '') + '</div>';
  }).join('');
  for (const b of $('kind-args').querySelectorAll('[data-fill]')) {
    b.onclick = () => fillArg(b.dataset.fill);
  }
  for (const a of Object.keys(k.vertex_args)) fillArg(a);
  fillPlane();
}
$('kind').onchange = showKind;

// A section's plane through the first picked vertex (on the baseline), normal to the span (y).
function fillPlane() {
  const input = $('kind-args').querySelector('[data-arg="plane"]');
  const v = [...view.selection][0];
  if (!input || v === undefined || app.state.dim !== 3) return;
  const origin = [0, 1, 2].map((j) => +app.baseline[3 * v + j].toPrecision(7));
  input.value = JSON.stringify({ origin, normal: [0, 1, 0] });
}

// Selected vertices, in picking order, fill the kind's vertex arguments one after the other
// (vertex_i gets the first, vertex_j the second; a list argument takes what is left).
function fillArg(arg) {
  const k = kindInfo();
  const sel = [...view.selection];
  let offset = 0;
  for (const [name, count] of Object.entries(k.vertex_args)) {
    const take = count > 0 ? count : Math.max(sel.length - offset, 0);
    if (name === arg) {
      const input = $('kind-args').querySelector(`[data-arg="${arg}"]`);
      const part = sel.slice(offset, offset + take);
      if (!input || !part.length) return;
      input.value = count === 1 ? String(part[0]) : JSON.stringify(part);
      return;
    }
    offset += take;
  }
}

function parseArg(text) {
  try { return JSON.parse(text); } catch { return text; }
}

$('add').onclick = () => {
  const k = kindInfo();
  const entry = { kind: k.kind };
  for (const input of $('kind-args').querySelectorAll('[data-arg]')) {
    if (input.value.trim() !== '') entry[input.dataset.arg] = parseArg(input.value.trim());
  }
  const name = $('new-name').value.trim();
  if (name) entry.name = name;
  act({ action: 'add_parameter', entry }).then((r) => { if (r.kind === 'state') { $('new-name').value = ''; } });
};

function setSelection(vertices) {
  view.selection = new Set(vertices);
  const list = [...view.selection];
  $('selection').textContent = list.length ? (list.length > 8 ? `${list.length} vertices` : list.join(', ')) : 'none';
  if (app.state) {
    view.setMarkers(app.state.parameters);
    const k = kindInfo();
    if (k) for (const a of Object.keys(k.vertex_args)) fillArg(a);
    fillPlane();
    view.render();
  }
}
$('clear-selection').onclick = () => setSelection([]);

// ------------------------------------------------------------------ parameters list
function fillParameters(parameters) {
  const box = $('parameters');
  box.innerHTML = '';
  for (const p of parameters) {
    const div = document.createElement('div');
    div.className = 'param';
    div.dataset.param = p.name;
    const rows = p.labels.map((label, i) => {
      const res = p.residuals[i] ?? 0;
      const [lo, hi] = p.bounds[i] || [null, null];
      const slider = lo !== null && hi !== null
        ? `<input type="range" data-label="${label}" min="${lo}" max="${hi}" step="${(hi - lo) / 200}" value="${p.targets[i]}">` : '';
      return `<div class="row">${label.split('.').slice(1).join('.')} <input type="number" step="any" data-label="${label}" value="${+p.targets[i].toPrecision(8)}">`
        + `${slider} <span class="residual ${res > 1e-8 ? 'warn' : ''}">${res > 1e-8 ? `not met: ${res.toExponential(1)}` : ''}</span></div>`;
    }).join('');
    div.innerHTML = `<div class="head"><span><b>${p.name}</b> <span class="kind">${p.kind}${p.role === 'design-variable' ? ' · design variable' : ''}</span></span>`
      + `<button data-remove="${p.name}" title="remove">×</button></div>${rows}`
      + `<div class="error" data-error-for="${p.name} ${p.labels.join(' ')}"></div>`;
    box.appendChild(div);
  }
  for (const input of box.querySelectorAll('input[data-label]')) {
    const send = () => {
      const v = parseFloat(input.value);
      if (Number.isFinite(v)) moveTargets({ [input.dataset.label]: v }, `field-${input.dataset.label}-${Date.now()}`, input.type === 'range');
    };
    if (input.type === 'range') input.oninput = send; else input.onchange = send;
  }
  for (const b of box.querySelectorAll('[data-remove]')) {
    b.onclick = () => act({ action: 'remove_parameter', name: b.dataset.remove });
  }
}

function fillColourChoices(parameters) {
  const sel = $('colour');
  const keep = sel.value;
  const labels = parameters.flatMap((p) => p.labels);
  sel.innerHTML = '<option value="none">none</option><option value="displacement">displacement</option>'
    + labels.map((l) => `<option value="sens:${l}">dT/d ${l}</option>`).join('');
  sel.value = [...sel.options].some((o) => o.value === keep) ? keep : 'none';
}
$('colour').onchange = () => {
  const v = $('colour').value;
  if (v.startsWith('sens:')) act({ action: 'colour', by: 'sensitivity', label: v.slice(5) });
  else act({ action: 'colour', by: v });
};

// Target moves: one in flight, the newest waiting (a drag sends many).
let rangeGesture = null;
function moveTargets(targets, gesture, coalesce) {
  if (coalesce) { rangeGesture = rangeGesture || gesture; gesture = rangeGesture; }
  app.latest = { action: 'set_target', targets, gesture };
  pump();
}
document.addEventListener('pointerup', () => { rangeGesture = null; });

async function pump() {
  if (app.inflight || !app.latest) return;
  const action = app.latest;
  app.latest = null;
  app.inflight = true;
  try { await act(action); } finally { app.inflight = false; }
  pump();
}

// ------------------------------------------------------------------ picking and dragging
const canvas = $('canvas');
let down = null;

canvas.addEventListener('pointerdown', (ev) => {
  if (ev.button !== 0 || !app.state) return;
  const marker = view.markerAt(ev.clientX, ev.clientY);
  if (marker && marker.userData.pilot) {
    const p = app.state.parameters.find((q) => q.name === marker.userData.param);
    const start = view.onPlane(ev.clientX, ev.clientY, marker.position);
    app.drag = { param: p, start, targets: p.targets.slice(), gesture: `drag-${p.name}-${Date.now()}` };
    view.controls.enabled = false;
    canvas.setPointerCapture(ev.pointerId);
    return;
  }
  down = { x: ev.clientX, y: ev.clientY, shift: ev.shiftKey };
  if ($('tool').value === 'brush') {
    view.controls.enabled = false;
    down.brushed = new Set(ev.shiftKey ? view.selection : []);
    brush(ev);
  }
});

// Brush: every vertex passed over (within the pick radius) joins the selection.
function brush(ev) {
  const v = view.pick(ev.clientX, ev.clientY, 18);
  if (v !== null && !down.brushed.has(v)) {
    down.brushed.add(v);
    setSelection([...down.brushed]);
  }
}

canvas.addEventListener('pointermove', (ev) => {
  if (app.drag) {
    const d = app.drag;
    const marker = view.vertex(d.param.vertices[0]);
    const now = view.onPlane(ev.clientX, ev.clientY, d.start || marker);
    if (!now || !d.start) return;
    const delta = now.clone().sub(d.start);
    const targets = {};
    d.param.labels.forEach((label, i) => {
      const comp = label.split('.').pop();
      targets[label] = d.targets[i] + delta[comp];
    });
    moveTargets(targets, d.gesture, false);
    return;
  }
  if (down && down.brushed) { brush(ev); return; }
  if (down && $('tool').value === 'box') {
    const r = canvas.getBoundingClientRect(), box = $('boxsel');
    box.style.display = 'block';
    box.style.left = `${Math.min(down.x, ev.clientX) - r.left}px`;
    box.style.top = `${Math.min(down.y, ev.clientY) - r.top}px`;
    box.style.width = `${Math.abs(ev.clientX - down.x)}px`;
    box.style.height = `${Math.abs(ev.clientY - down.y)}px`;
  }
});

canvas.addEventListener('pointerup', (ev) => {
  if (app.drag) {
    app.drag = null;
    view.controls.enabled = true;
    return;
  }
  if (!down) return;
  const moved = Math.hypot(ev.clientX - down.x, ev.clientY - down.y);
  const tool = $('tool').value;
  if (down.brushed) {
    view.controls.enabled = true;
    down = null;
    return;
  }
  if (tool === 'box' && moved > 4) {
    $('boxsel').style.display = 'none';
    const inside = view.inBox(down.x, down.y, ev.clientX, ev.clientY);
    setSelection(down.shift ? [...view.selection, ...inside] : inside);
  } else if (moved <= 4) {
    const v = view.pick(ev.clientX, ev.clientY);
    if (v !== null) {
      if (tool === 'pilot') {
        const comps = [...document.querySelectorAll('#pilot-components input:checked')].map((i) => i.dataset.comp).join('');
        act({ action: 'add_parameter', entry: { kind: 'pilot-point', vertex: v, components: comps || undefined } });
      } else {
        const sel = down.shift || tool === 'box' ? [...view.selection, v] : [v];
        setSelection(sel);
      }
    }
  }
  $('boxsel').style.display = 'none';
  down = null;
});

// ------------------------------------------------------------------ toolbar
$('undo').onclick = () => act({ action: 'undo' });
$('redo').onclick = () => act({ action: 'redo' });
document.addEventListener('keydown', (ev) => {
  if (ev.target.tagName === 'INPUT') return;
  if ((ev.ctrlKey || ev.metaKey) && ev.key === 'z') act({ action: 'undo' });
  if ((ev.ctrlKey || ev.metaKey) && ev.key === 'y') act({ action: 'redo' });
});
$('save').onclick = () => act({ action: 'save', path: $('save-name').value, overwrite: app.savedOnce === $('save-name').value })
  .then((r) => { if (r.kind === 'saved') app.savedOnce = $('save-name').value; });
$('export').onclick = () => act({ action: 'export', path: $('export-name').value, overwrite: app.exportedOnce === $('export-name').value })
  .then((r) => { if (r.kind === 'exported') app.exportedOnce = $('export-name').value; });
$('png').onclick = () => {
  view.renderNow();
  const a = document.createElement('a');
  a.href = canvas.toDataURL('image/png');
  a.download = `${app.state.name || 'studio'}.png`;
  a.click();
};
$('show-lattice').onchange = () => { view.groups.lattice.visible = $('show-lattice').checked; view.render(); };
$('show-ghost').onchange = () => { view.groups.ghost.visible = $('show-ghost').checked; view.render(); };
$('upload').onchange = async () => {
  const file = $('upload').files[0];
  if (!file) return;
  const reply = await channel.post('/api/upload', file, { name: file.name });
  if (reply.kind === 'error') showError(reply);
  else { clearErrors(); applyState(reply); }
  $('upload').value = '';
};

// ------------------------------------------------------------------ start
app.act = act;
channel.ready.then(() => act({ action: 'state' })).then(() => { app.ready = true; })
  .catch((e) => showError({ message: String(e.message || e), culprit: '*' }));
