// Quill Studio: teach a skill by drawing, see what was learned, and have a robot write it.
// It uses the server's public HTTP API only (the same routes as every other client), so
// what it does, a script can do too. No library, no build step: the server embeds this
// file as it is.

const SIZE = 600; // the sheet's viewBox, px
const BOX = 0.1; // the writing box, m (architecture.md §1's data: a 0.1 m square, y up)
const SVG = 'http://www.w3.org/2000/svg';
const FINAL = new Set(['succeeded', 'failed', 'cancelled']);

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------------------------------
// The API

class ApiError extends Error {
  constructor(status, detail) {
    super(detail);
    this.status = status;
  }
}

function token() {
  return sessionStorage.getItem('quill.token') || '';
}

function headers(extra = {}) {
  const h = { ...extra };
  if (token()) h.Authorization = `Bearer ${token()}`;
  return h;
}

/** A request to the API; resolves to the response, or throws ApiError with the problem's
 * detail (RFC 9457) for an error status, or a TypeError when the server does not answer. */
async function api(method, path, { json, body, type } = {}) {
  const init = { method, headers: headers() };
  if (json !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(json);
  } else if (body !== undefined) {
    init.headers['Content-Type'] = type || 'application/json';
    init.body = body;
  }
  const response = await fetch(path, init);
  if (!response.ok) {
    let detail = `${response.status} ${response.statusText}`;
    try {
      const problem = await response.json();
      detail = problem.detail || problem.title || detail;
    } catch (_) {
      // not a problem document: the status says it
    }
    throw new ApiError(response.status, detail);
  }
  return response;
}

async function apiJson(method, path, options) {
  const response = await api(method, path, options);
  return response.status === 204 ? null : response.json();
}

/** Server-sent events of `path`, read through fetch so that the token goes with them. */
async function* events(path, signal) {
  const response = await fetch(path, { headers: headers(), signal });
  if (!response.ok) {
    let detail = `${response.status}`;
    try {
      detail = (await response.json()).detail || detail;
    } catch (_) {
      // the status says it
    }
    throw new ApiError(response.status, detail);
  }
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = '';
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buffer += value;
    let end;
    while ((end = buffer.indexOf('\n\n')) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let event = 'message';
      const data = [];
      for (const line of block.split('\n')) {
        if (line.startsWith('event:')) event = line.slice(6).trim();
        else if (line.startsWith('data:')) data.push(line.slice(5).replace(/^ /, ''));
      }
      if (data.length) yield { event, data: data.join('\n') };
    }
  }
}

// ---------------------------------------------------------------------------------------
// Messages

function say(text) {
  $('messages').textContent = text;
  $('errors').textContent = '';
}

function complain(text) {
  $('errors').textContent = text;
  $('messages').textContent = '';
}

/** What went wrong with `what`, in words a user can act on. */
function explain(error, what) {
  if (error instanceof ApiError) {
    if (error.status === 401) return `${what}: ${error.message}. Enter the API token at the top.`;
    if (error.status === 403) {
      return `${what}: ${error.message}. Teaching, learning and sending need a token that may write.`;
    }
    return `${what}: ${error.message}`;
  }
  return `${what}: the server did not answer (has quill-server stopped?). Nothing was changed; what you drew is kept here, so try again once the server is back.`;
}

// ---------------------------------------------------------------------------------------
// The sheet: metres on the paper to the SVG's pixels and back

function toPx([x, y]) {
  return [(x / BOX) * SIZE, (1 - y / BOX) * SIZE];
}

function svg(tag, attributes = {}, parent = null) {
  const element = document.createElementNS(SVG, tag);
  for (const [name, value] of Object.entries(attributes)) element.setAttribute(name, value);
  if (parent) parent.appendChild(element);
  return element;
}

function points(path) {
  return path.map((p) => toPx(p).map((v) => v.toFixed(2)).join(',')).join(' ');
}

function clear(id) {
  const layer = $(id);
  while (layer.firstChild) layer.removeChild(layer.firstChild);
  return layer;
}

function drawGrid() {
  const grid = clear('grid');
  grid.setAttribute('class', 'grid');
  for (let i = 1; i < 10; i += 1) {
    const v = (i * SIZE) / 10;
    svg('line', { x1: v, y1: 0, x2: v, y2: SIZE }, grid);
    svg('line', { x1: 0, y1: v, x2: SIZE, y2: v }, grid);
  }
}

// ---------------------------------------------------------------------------------------
// State

const state = {
  skills: [],
  skill: null, // the current skill's record
  demos: [], // [{record, body}] in upload order
  model: null, // the latest learned skill
  job: null, // the latest job's id
  drawing: [], // strokes of the demo being drawn: {t, p, pressure}
  stroke: null, // the stroke under the pen
  t0: null, // the demo's first time stamp (ms)
  pointer: null,
  preview: { busy: false, again: false },
  robotStream: null,
  penTrace: [],
  lastRollout: null,
};

function currentSkillId() {
  const match = window.location.pathname.match(/^\/skills\/([^/]+)$/);
  return match ? decodeURIComponent(match[1]) : null;
}

// ---------------------------------------------------------------------------------------
// Skills

async function loadSkills() {
  try {
    state.skills = await apiJson('GET', '/v1/skills');
  } catch (error) {
    state.skills = [];
    renderSkills();
    const target = $('skill').hidden ? $('welcome') : null;
    complainAnywhere(explain(error, 'The skills could not be listed'), target);
    return;
  }
  renderSkills();
}

function complainAnywhere(text, welcome) {
  if (welcome) {
    let p = $('welcome-error');
    if (!p) {
      p = document.createElement('p');
      p.id = 'welcome-error';
      p.setAttribute('role', 'alert');
      p.className = 'welcome-error';
      welcome.appendChild(p);
    }
    p.textContent = text;
  } else {
    complain(text);
  }
}

function renderSkills() {
  const list = $('skills');
  list.replaceChildren();
  for (const skill of state.skills) {
    const item = document.createElement('li');
    if (state.skill && skill.id === state.skill.id) item.className = 'current';
    const link = document.createElement('a');
    link.href = `/skills/${encodeURIComponent(skill.id)}`;
    if (skill.glyph) {
      const glyph = document.createElement('span');
      glyph.className = 'glyph';
      glyph.textContent = skill.glyph;
      link.appendChild(glyph);
    }
    link.appendChild(document.createTextNode(skill.name));
    link.addEventListener('click', (event) => {
      event.preventDefault();
      navigate(link.getAttribute('href'));
    });
    item.appendChild(link);
    const remove = document.createElement('button');
    remove.type = 'button';
    remove.className = 'danger';
    remove.textContent = 'Delete';
    remove.setAttribute('aria-label', `Delete skill ${skill.name}`);
    remove.addEventListener('click', () => deleteSkill(skill, remove));
    item.appendChild(remove);
    list.appendChild(item);
  }
  list.dataset.count = String(state.skills.length);
  if (document.body.dataset.ready !== 'true') {
    // Time from the start of navigation to the skills listed: the page's own ready figure.
    document.body.dataset.readyMs = performance.now().toFixed(1);
  }
  document.body.dataset.ready = 'true';
}

async function createSkill(event) {
  event.preventDefault();
  const name = $('skill-name').value.trim();
  const glyph = $('skill-glyph').value.trim();
  const request = { name };
  if (glyph) request.glyph = glyph;
  try {
    const skill = await apiJson('POST', '/v1/skills', { json: request });
    $('skill-name').value = '';
    $('skill-glyph').value = '';
    await loadSkills();
    navigate(`/skills/${encodeURIComponent(skill.id)}`);
  } catch (error) {
    const welcome = $('skill').hidden ? $('welcome') : null;
    complainAnywhere(explain(error, 'The skill was not created'), welcome);
  }
}

async function deleteSkill(skill, button) {
  // Two clicks: a skill's demonstrations and models go with it.
  if (button.dataset.armed !== 'true') {
    button.dataset.armed = 'true';
    button.textContent = 'Really delete?';
    setTimeout(() => {
      button.dataset.armed = 'false';
      button.textContent = 'Delete';
    }, 4000);
    return;
  }
  try {
    await api('DELETE', `/v1/skills/${encodeURIComponent(skill.id)}`);
    if (state.skill && state.skill.id === skill.id) navigate('/');
    await loadSkills();
  } catch (error) {
    complainAnywhere(explain(error, `The skill ${skill.name} was not deleted`), $('skill').hidden ? $('welcome') : null);
  }
}

function navigate(path) {
  if (window.location.pathname !== path) window.history.pushState({}, '', path);
  route();
}

async function route() {
  const id = currentSkillId();
  stopRobotStream();
  if (!id) {
    state.skill = null;
    $('skill').hidden = true;
    $('welcome').hidden = false;
    renderSkills();
    return;
  }
  $('welcome').hidden = true;
  $('skill').hidden = false;
  say('');
  try {
    state.skill = await apiJson('GET', `/v1/skills/${encodeURIComponent(id)}`);
  } catch (error) {
    state.skill = null;
    $('skill-title').textContent = 'No such skill';
    complain(explain(error, `The skill ${id} could not be read`));
    return;
  }
  const title = state.skill.glyph ? `${state.skill.glyph} ${state.skill.name}` : state.skill.name;
  $('skill-title').textContent = title;
  document.title = `${title} · Quill Studio`;
  renderSkills();
  discardDrawing();
  state.model = null;
  state.job = null;
  state.penTrace = [];
  clear('layer-pen');
  clear('layer-preview');
  $('learn-progress').value = 0;
  $('learn-state').textContent = '';
  await Promise.all([loadDemos(), loadModel(), loadRobots()]);
}

// ---------------------------------------------------------------------------------------
// Demonstrations

async function loadDemos() {
  const id = state.skill.id;
  try {
    const records = await apiJson('GET', `/v1/skills/${encodeURIComponent(id)}/demos`);
    const bodies = await Promise.all(
      records.map((r) => apiJson('GET', `/v1/skills/${encodeURIComponent(id)}/demos/${encodeURIComponent(r.id)}`)),
    );
    state.demos = records.map((record, i) => ({ record, body: bodies[i] }));
  } catch (error) {
    complain(explain(error, 'The demonstrations could not be read'));
    return;
  }
  renderDemos();
}

function excludedDemos() {
  const excluded = new Map();
  for (const e of state.model?.selection?.excluded ?? []) excluded.set(e.demo, e);
  return excluded;
}

function renderDemos() {
  const list = $('demos');
  list.replaceChildren();
  const layer = clear('layer-demos');
  const excluded = excludedDemos();
  state.demos.forEach(({ record, body }, i) => {
    const aside = excluded.get(i);
    const item = document.createElement('li');
    item.textContent = `${record.strokes} strokes, ${record.samples} samples`;
    if (aside) {
      item.className = 'excluded';
      item.textContent += ` — set aside (${aside.reason}): ${aside.detail}`;
    }
    const remove = document.createElement('button');
    remove.type = 'button';
    remove.textContent = 'Delete';
    remove.setAttribute('aria-label', `Delete demo ${i + 1}`);
    remove.addEventListener('click', () => deleteDemo(record));
    item.appendChild(remove);
    list.appendChild(item);
    if (!$('show-demos').checked) return;
    for (const stroke of body.strokes) {
      const line = svg('polyline', { class: aside ? 'demo excluded' : 'demo', points: points(stroke.p ?? stroke.xy), 'data-demo': i }, layer);
      if (aside) svg('title', {}, line).textContent = `demo ${i + 1} set aside: ${aside.reason} (${aside.detail})`;
    }
  });
  list.dataset.count = String(state.demos.length);
}

async function deleteDemo(record) {
  try {
    await api('DELETE', `/v1/skills/${encodeURIComponent(state.skill.id)}/demos/${encodeURIComponent(record.id)}`);
    say('The demo was deleted.');
    await loadDemos();
  } catch (error) {
    complain(explain(error, 'The demo was not deleted'));
  }
}

// ---------------------------------------------------------------------------------------
// Drawing: Pointer Events, every coalesced sample, the events' own time stamps

function sample(event) {
  const rect = $('sheet').getBoundingClientRect();
  const x = ((event.clientX - rect.left) / rect.width) * BOX;
  const y = (1 - (event.clientY - rect.top) / rect.height) * BOX;
  const stroke = state.stroke;
  let t = (event.timeStamp - state.t0) / 1000;
  const last = stroke.t.length ? stroke.t[stroke.t.length - 1] : null;
  // Two events may carry one time stamp; time must increase strictly (architecture.md §1).
  if (last !== null && t <= last) t = last + 1e-4;
  if (stroke.previousEnd !== null && stroke.t.length === 0 && t <= stroke.previousEnd) {
    t = stroke.previousEnd + 1e-4;
  }
  stroke.t.push(Number(t.toFixed(6)));
  stroke.p.push([Number(x.toFixed(7)), Number(y.toFixed(7))]);
  if (event.pointerType === 'pen') stroke.pressure.push(event.pressure);
}

function penDown(event) {
  if (event.button !== 0 || !state.skill) return;
  event.preventDefault();
  $('sheet').setPointerCapture(event.pointerId);
  state.pointer = event.pointerId;
  if (state.t0 === null) state.t0 = event.timeStamp;
  const previous = state.drawing[state.drawing.length - 1];
  state.stroke = {
    t: [],
    p: [],
    pressure: [],
    previousEnd: previous ? previous.t[previous.t.length - 1] : null,
  };
  sample(event);
  drawInk();
}

function penMove(event) {
  if (state.stroke === null || event.pointerId !== state.pointer) return;
  const all = typeof event.getCoalescedEvents === 'function' ? event.getCoalescedEvents() : [];
  for (const e of all.length ? all : [event]) sample(e);
  scheduleInk();
}

let inkScheduled = false;

/** Redraws the ink once per frame, however many events came in: the pointer handlers stay
 * short, so that the browser delivers the next events on time. */
function scheduleInk() {
  if (inkScheduled) return;
  inkScheduled = true;
  requestAnimationFrame(() => {
    inkScheduled = false;
    drawInk();
  });
}

function penUp(event) {
  if (state.stroke === null || event.pointerId !== state.pointer) return;
  const stroke = state.stroke;
  state.stroke = null;
  state.pointer = null;
  const done = { t: stroke.t, p: stroke.p };
  if (stroke.pressure.length === stroke.t.length && stroke.pressure.length > 0) done.pressure = stroke.pressure;
  state.drawing.push(done);
  drawInk();
}

function drawInk() {
  const layer = clear('layer-ink');
  const strokes = state.stroke ? [...state.drawing, state.stroke] : state.drawing;
  for (const stroke of strokes) {
    if (stroke.p.length === 1) {
      const [x, y] = toPx(stroke.p[0]);
      svg('circle', { class: 'ink', cx: x, cy: y, r: 1.5 }, layer);
    } else {
      svg('polyline', { class: 'ink', points: points(stroke.p) }, layer);
    }
  }
  const samples = strokes.reduce((n, s) => n + s.t.length, 0);
  $('drawing-state').textContent = strokes.length
    ? `drawing: ${strokes.length} stroke${strokes.length === 1 ? '' : 's'}, ${samples} samples`
    : '';
}

function discardDrawing() {
  state.drawing = [];
  state.stroke = null;
  state.t0 = null;
  drawInk();
}

async function finishDemo() {
  if (!state.skill) return;
  if (state.drawing.length === 0) {
    complain('Draw at least one stroke on the sheet first: pen down, move, pen up.');
    return;
  }
  const demo = { strokes: state.drawing };
  try {
    const reply = await apiJson('POST', `/v1/skills/${encodeURIComponent(state.skill.id)}/demos`, { json: demo });
    const samples = state.drawing.reduce((n, s) => n + s.t.length, 0);
    discardDrawing();
    say(`Demo stored (${demo.strokes.length} strokes, ${samples} samples): ${reply.demos.join(', ')}.`);
    await loadDemos();
  } catch (error) {
    complain(explain(error, 'The demo was refused'));
  }
}

async function dropFile(event) {
  event.preventDefault();
  $('sheet').classList.remove('drop');
  await uploadFile(event.dataTransfer?.files?.[0]);
}

/** Uploads a JSON or CSV demo file (one demo or a set), dropped on the sheet or picked. */
async function uploadFile(file) {
  if (!state.skill || !file) return;
  const text = await file.text();
  const type = /\.csv$/i.test(file.name) || file.type === 'text/csv' ? 'text/csv' : 'application/json';
  try {
    const reply = await apiJson('POST', `/v1/skills/${encodeURIComponent(state.skill.id)}/demos`, { body: text, type });
    say(`${file.name}: ${reply.demos.length} demo${reply.demos.length === 1 ? '' : 's'} stored.`);
    await loadDemos();
  } catch (error) {
    complain(explain(error, `${file.name} was refused`));
  }
}

// ---------------------------------------------------------------------------------------
// Learning

async function learn() {
  if (!state.skill) return;
  const progress = $('learn-progress');
  progress.value = 0;
  $('learn-state').textContent = 'starting';
  let job;
  try {
    job = await apiJson('POST', `/v1/skills/${encodeURIComponent(state.skill.id)}/jobs`, { json: {} });
  } catch (error) {
    $('learn-state').textContent = '';
    complain(explain(error, 'Learning did not start'));
    return;
  }
  state.job = job.id;
  say(`Learning (job ${job.id}).`);
  let final = null;
  try {
    for await (const message of events(`/v1/jobs/${encodeURIComponent(job.id)}/events`)) {
      const event = JSON.parse(message.data);
      if (event.mixtures_total) {
        progress.max = event.mixtures_total;
        progress.value = event.mixtures_done ?? 0;
      }
      $('learn-state').textContent = event.stage ? `${event.state}: ${event.stage}` : event.state;
      if (FINAL.has(event.state)) {
        final = event;
        break;
      }
    }
  } catch (error) {
    complain(explain(error, 'Learning could not be followed'));
    return;
  }
  if (!final) {
    complain('The job\'s event stream ended before the job did.');
    return;
  }
  if (final.state !== 'succeeded') {
    $('learn-state').textContent = final.state;
    complain(`Learning ${final.state}: ${final.problem?.detail ?? final.error ?? 'no reason given'}`);
    return;
  }
  progress.value = progress.max;
  $('learn-state').textContent = 'succeeded';
  await loadModel();
  say('Learned.');
}

async function loadModel() {
  try {
    const response = await api('GET', `/v1/skills/${encodeURIComponent(state.skill.id)}/model`);
    // The job that learned it (its recording is the .rrd download), from the Link header.
    const job = /<\/v1\/jobs\/([^>/]+)>;\s*rel="job"/.exec(response.headers.get('Link') ?? '');
    if (job) state.job = decodeURIComponent(job[1]);
    state.model = await response.json();
  } catch (error) {
    state.model = null;
    if (!(error instanceof ApiError && error.status === 409)) {
      complain(explain(error, 'The learned skill could not be read'));
    }
  }
  renderModel();
  renderDemos();
  renderComponents();
}

function renderModel() {
  const tube = clear('layer-tube');
  const mean = clear('layer-mean');
  const rollout = clear('layer-rollout');
  const summary = $('model-summary');
  const model = state.model;
  $('download-skill').disabled = !model;
  $('download-recording').disabled = !model || !state.job;
  if (!model) {
    summary.textContent = 'Not learned yet.';
    return;
  }
  let components = 0;
  let acag = 0;
  for (const stroke of model.strokes) {
    for (const mixture of stroke.mixtures) {
      components += mixture.components.length;
      acag += mixture.components.filter((c) => c.kind === 'acag').length;
    }
  }
  const used = model.selection?.used?.length ?? model.stats?.demos;
  const excluded = model.selection?.excluded ?? [];
  summary.textContent = `Learned from ${used} demo${used === 1 ? '' : 's'}: ${model.strokes.length} strokes, ${components} components (${acag} AcaG)`
    + (excluded.length ? `; set aside: ${excluded.map((e) => `demo ${e.demo + 1} (${e.reason})`).join(', ')}` : '')
    + '.';
  if (model.dims !== 2) return;
  model.strokes.forEach((stroke, k) => {
    const { mean: m, var: v } = stroke.gmr;
    if ($('show-tube').checked) {
      const upper = [];
      const lower = [];
      for (let i = 0; i < m.length; i += 1) {
        const a = m[Math.max(0, i - 1)];
        const b = m[Math.min(m.length - 1, i + 1)];
        let [dx, dy] = [b[0] - a[0], b[1] - a[1]];
        const norm = Math.hypot(dx, dy) || 1;
        [dx, dy] = [dx / norm, dy / norm];
        const [nx, ny] = [-dy, dx];
        // The variance across the path: σ² along the normal.
        const sigma = Math.sqrt(Math.max(0, v[i][0] * nx * nx + v[i][1] * ny * ny));
        upper.push([m[i][0] + 2 * sigma * nx, m[i][1] + 2 * sigma * ny]);
        lower.push([m[i][0] - 2 * sigma * nx, m[i][1] - 2 * sigma * ny]);
      }
      svg('polygon', { class: 'tube', points: points([...upper, ...lower.reverse()]), 'data-stroke': k }, tube);
    }
    svg('polyline', { class: 'gmr-mean', points: points(m), 'data-stroke': k }, mean);
    if ($('show-rollout').checked) {
      svg('polyline', { class: 'rollout', points: points(stroke.rollout.p), 'data-stroke': k }, rollout);
    }
  });
}

function renderComponents() {
  const panel = $('components-panel');
  panel.hidden = !$('show-components').checked;
  const box = $('components');
  box.replaceChildren();
  if (panel.hidden || !state.model) return;
  const W = 260;
  const H = 120;
  state.model.strokes.forEach((stroke, k) => {
    stroke.mixtures.forEach((mixture, d) => {
      const plot = svg('svg', { width: W, height: H, viewBox: `0 0 ${W} ${H}`, 'aria-label': `stroke ${k + 1}, coordinate ${d}` });
      const path = stroke.gmr.t.map((t, i) => [t, stroke.gmr.mean[i][d]]);
      const values = path.map((p) => p[1]);
      for (const c of mixture.components) {
        if (c.kind === 'gaussian') {
          values.push(c.mean[1] - 2 * Math.sqrt(c.covariance[1][1]), c.mean[1] + 2 * Math.sqrt(c.covariance[1][1]));
        } else {
          values.push(...c.axis.map((p) => p[1]));
        }
      }
      const lo = Math.min(...values);
      const hi = Math.max(...values);
      const span = hi - lo || 1;
      const duration = stroke.duration || 1;
      const at = ([t, x]) => [6 + (t / duration) * (W - 12), H - 6 - ((x - lo) / span) * (H - 20)];
      const line = (p) => p.map((q) => at(q).map((v) => v.toFixed(1)).join(',')).join(' ');
      svg('polyline', { class: 'points', points: line(path) }, plot);
      for (const c of mixture.components) {
        if (c.kind === 'gaussian') {
          const [[a, b], [, cc]] = c.covariance;
          const l11 = Math.sqrt(Math.max(a, 0));
          const l21 = l11 > 0 ? b / l11 : 0;
          const l22 = Math.sqrt(Math.max(cc - l21 * l21, 0));
          const ring = [];
          for (let i = 0; i <= 40; i += 1) {
            const u = (2 * Math.PI * i) / 40;
            const [s, co] = [Math.sin(u), Math.cos(u)];
            ring.push([c.mean[0] + 2 * l11 * co, c.mean[1] + 2 * (l21 * co + l22 * s)]);
          }
          svg('polygon', { class: 'gaussian', points: line(ring) }, plot);
        } else {
          svg('polyline', { class: 'acag', points: line(c.axis) }, plot);
        }
      }
      svg('text', { x: 6, y: 12 }, plot).textContent = `stroke ${k + 1}, ${'xyz'[d] ?? d}: ${mixture.components.length} components`;
      box.appendChild(plot);
    });
  });
}

async function download(path, name, type) {
  try {
    const response = await api('GET', path);
    const blob = new Blob([await response.arrayBuffer()], { type });
    const url = URL.createObjectURL(blob);
    const link = document.createElement('a');
    link.href = url;
    link.download = name;
    document.body.appendChild(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  } catch (error) {
    complain(explain(error, `${name} could not be downloaded`));
  }
}

// ---------------------------------------------------------------------------------------
// Rollouts: the sliders preview, the robot writes

function rolloutRequest() {
  const value = (id) => Number($(id).value);
  return {
    scale: value('scale'),
    rotation: (value('rotation') * Math.PI) / 180,
    origin: [value('origin-x'), value('origin-y')],
    duration: value('duration'),
  };
}

function showSliderValues() {
  for (const id of ['scale', 'rotation', 'origin-x', 'origin-y', 'duration']) {
    $(`${id}-value`).textContent = $(id).value;
  }
}

/** Pen-down runs of a trajectory, on the paper. */
function penRuns(trajectory) {
  const runs = [];
  let run = [];
  trajectory.p.forEach((p, i) => {
    const down = trajectory.pen_down?.length ? trajectory.pen_down[i] : true;
    if (down) run.push(p);
    else if (run.length) {
      runs.push(run);
      run = [];
    }
  });
  if (run.length) runs.push(run);
  return runs;
}

async function preview() {
  showSliderValues();
  if (!state.model) return;
  if (state.preview.busy) {
    state.preview.again = true;
    return;
  }
  state.preview.busy = true;
  try {
    do {
      state.preview.again = false;
      const started = performance.now();
      const trajectory = await apiJson('POST', `/v1/skills/${encodeURIComponent(state.skill.id)}/rollouts`, { json: rolloutRequest() });
      const elapsed = performance.now() - started;
      const layer = clear('layer-preview');
      for (const run of penRuns(trajectory)) svg('polyline', { class: 'preview', points: points(run) }, layer);
      const seconds = trajectory.t[trajectory.t.length - 1];
      $('preview-state').textContent = `preview: ${trajectory.t.length} samples, ${seconds.toFixed(1)} s, round trip ${elapsed.toFixed(0)} ms`;
      $('preview-state').dataset.roundTripMs = elapsed.toFixed(2);
      $('preview-state').dataset.previews = String(Number($('preview-state').dataset.previews ?? 0) + 1);
    } while (state.preview.again);
  } catch (error) {
    complain(explain(error, 'The rollout could not be previewed'));
  } finally {
    state.preview.busy = false;
  }
}

async function loadRobots() {
  const select = $('robot');
  const chosen = select.value;
  try {
    const { robots } = await apiJson('GET', '/v1/robots');
    select.replaceChildren();
    for (const robot of robots) {
      const option = document.createElement('option');
      option.value = robot.robot;
      option.textContent = robot.alive ? robot.robot : `${robot.robot} (gone)`;
      select.appendChild(option);
    }
    if (chosen && robots.some((r) => r.robot === chosen)) select.value = chosen;
    if (!robots.length) $('robot-status').textContent = 'No robot bridge has been seen: start `quill-bridge run --sim`, then Refresh robots.';
  } catch (error) {
    complain(explain(error, 'The robots could not be listed'));
  }
}

function robotStatus(text, kind = '') {
  const status = $('robot-status');
  status.textContent = text;
  status.className = kind;
}

function describeStatus(event) {
  switch (event.state) {
    case 'accepted': {
      const r = event.report;
      return r ? `accepted: a plan of ${r.duration_s.toFixed(1)} s (slowed ${r.slowdown.toFixed(2)}× for the arm's limits), ${r.points} points checked` : 'accepted';
    }
    case 'rejected': return `rejected: ${event.reason}`;
    case 'queued': return 'queued behind the running trajectory';
    case 'executing': return `executing: ${(100 * event.progress).toFixed(0)} %`;
    case 'done': return 'done';
    case 'stopped': return `stopped${event.reason ? `: ${event.reason}` : ''}`;
    default: return event.state;
  }
}

function stopRobotStream() {
  if (state.robotStream) state.robotStream.abort();
  state.robotStream = null;
}

/** Follows the robot's status and pen over `GET /v1/robots/{robot}/events`. */
async function followRobot(robot) {
  stopRobotStream();
  const controller = new AbortController();
  state.robotStream = controller;
  try {
    for await (const message of events(`/v1/robots/${encodeURIComponent(robot)}/events`, controller.signal)) {
      if (message.event === 'status') {
        const event = JSON.parse(message.data);
        if (state.lastRollout && event.trajectory !== state.lastRollout) continue;
        robotStatus(describeStatus(event), event.state);
      } else if (message.event === 'pen') {
        addPen(JSON.parse(message.data));
      } else if (message.event === 'lagged') {
        // The relay dropped events this page was too slow for: the trace has a gap.
        const layer = $('layer-pen');
        layer.dataset.missed = String(Number(layer.dataset.missed ?? 0) + JSON.parse(message.data).missed);
      }
    }
  } catch (error) {
    if (controller.signal.aborted) return;
    robotStatus(explain(error, `${robot}'s events stopped`), 'rejected');
  }
}

function addPen(sample) {
  const trace = state.penTrace;
  if (sample.down) {
    if (!trace.length || trace[trace.length - 1].ended) trace.push({ points: [], ended: false });
    trace[trace.length - 1].points.push(sample.xy);
  } else if (trace.length) {
    trace[trace.length - 1].ended = true;
  }
  const layer = clear('layer-pen');
  for (const run of trace) {
    if (run.points.length > 1) svg('polyline', { class: 'pen-trace', points: points(run.points) }, layer);
  }
  const samples = trace.reduce((n, r) => n + r.points.length, 0);
  layer.dataset.samples = String(samples);
}

async function sendToRobot() {
  const robot = $('robot').value;
  if (!state.model) {
    complain('Learn the skill first: there is nothing to send yet.');
    return;
  }
  if (!robot) {
    complain('No robot to send to: start a bridge (`quill-bridge run --sim`), then Refresh robots.');
    return;
  }
  state.penTrace = [];
  state.lastRollout = null;
  clear('layer-pen');
  const following = followRobot(robot);
  try {
    const response = await api('POST', `/v1/skills/${encodeURIComponent(state.skill.id)}/rollouts`, { json: { ...rolloutRequest(), robot } });
    const trajectory = await response.json();
    state.lastRollout = trajectory.rollout;
    robotStatus('sent; waiting for the bridge\'s verdict');
    const location = response.headers.get('Location');
    if (location) {
      const outcome = await apiJson('GET', `${location}?wait=10`);
      if (outcome.verdict === 'pending') {
        robotStatus(`no answer from ${robot} within 10 s: is its bridge running?`, 'rejected');
      } else if (outcome.verdict === 'rejected') {
        robotStatus(`rejected: ${outcome.reason}`, 'rejected');
      } else if (outcome.state === 'accepted' || outcome.state === 'queued') {
        robotStatus(describeStatus({ state: outcome.state, report: outcome.report, progress: outcome.progress }), outcome.state);
      }
    }
  } catch (error) {
    robotStatus(explain(error, 'The rollout was not sent'), 'rejected');
  }
  return following;
}

async function stopRobot() {
  const robot = $('robot').value;
  if (!robot) return;
  try {
    await api('POST', `/v1/robots/${encodeURIComponent(robot)}/stop`);
    robotStatus(`stop sent to ${robot}`);
  } catch (error) {
    robotStatus(explain(error, 'The stop was not sent'), 'rejected');
  }
}

// ---------------------------------------------------------------------------------------
// Wiring

function start() {
  drawGrid();
  const tokenInput = $('token');
  tokenInput.value = token();
  tokenInput.addEventListener('change', () => {
    sessionStorage.setItem('quill.token', tokenInput.value.trim());
    loadSkills();
    route();
  });
  $('create-skill').addEventListener('submit', createSkill);
  const sheet = $('sheet');
  sheet.addEventListener('pointerdown', penDown);
  sheet.addEventListener('pointermove', penMove);
  sheet.addEventListener('pointerup', penUp);
  sheet.addEventListener('pointercancel', penUp);
  sheet.addEventListener('dragover', (event) => {
    event.preventDefault();
    sheet.classList.add('drop');
  });
  sheet.addEventListener('dragleave', () => sheet.classList.remove('drop'));
  sheet.addEventListener('drop', dropFile);
  $('demo-file').addEventListener('change', async (event) => {
    const input = event.target;
    await uploadFile(input.files?.[0]);
    input.value = '';
  });
  $('finish-demo').addEventListener('click', finishDemo);
  $('discard-drawing').addEventListener('click', discardDrawing);
  $('learn').addEventListener('click', learn);
  $('download-skill').addEventListener('click', () => download(`/v1/skills/${encodeURIComponent(state.skill.id)}/model`, `${state.skill.name}.skill.json`, 'application/json'));
  $('download-recording').addEventListener('click', () => download(`/v1/jobs/${encodeURIComponent(state.job)}/recording`, `${state.skill.name}.rrd`, 'application/x-rerun'));
  for (const id of ['show-demos', 'show-tube', 'show-rollout']) {
    $(id).addEventListener('change', () => {
      renderModel();
      renderDemos();
    });
  }
  $('show-components').addEventListener('change', renderComponents);
  for (const id of ['scale', 'rotation', 'origin-x', 'origin-y', 'duration']) $(id).addEventListener('input', preview);
  $('refresh-robots').addEventListener('click', loadRobots);
  $('send-to-robot').addEventListener('click', sendToRobot);
  $('stop-robot').addEventListener('click', stopRobot);
  window.addEventListener('popstate', route);
  loadSkills();
  route();
}

start();
