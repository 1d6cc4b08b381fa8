// Copyright 2026 Mission Planner Maintainers
// SPDX-License-Identifier: Apache-2.0

// The dashboard page: draws the mission the server pushes on /ws, sends the operator's
// commands to /api/command. Every text that came from a topic (robot and task names, reasons)
// goes into the page as textContent or an attribute value, never as markup.
'use strict';

const SVG = 'http://www.w3.org/2000/svg';
const SIZE = 1000;
const STATUS = ['open', 'in progress', 'done', 'cancelled'];
const STATUS_COLOURS = ['#9e9e9e', '#f59e0b', '#16a34a', '#7f1d1d'];
const AGENT_COLOURS = ['#1f77b4', '#d62728', '#9467bd', '#8c564b', '#17becf', '#bcbd22',
                       '#e377c2', '#ff7f0e', '#2ca02c', '#7f7f7f'];

const page = {
  state: null, map: null, mapImage: null, selected: null, adding: false, frame: 0,
  dragging: null,
  token: document.querySelector('meta[name="dashboard-token"]').content,
};

function $(id) { return document.getElementById(id); }

function el(tag, attrs, text) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, String(v));
  if (text !== undefined) node.textContent = text;
  return node;
}

function cell(row, text, cls) {
  const td = document.createElement('td');
  td.textContent = text;
  if (cls) td.className = cls;
  row.appendChild(td);
  return td;
}

function fmt(value, digits, unit) {
  return value === null || value === undefined ? '–' : value.toFixed(digits) + (unit || '');
}

function agentColour(i) { return AGENT_COLOURS[i % AGENT_COLOURS.length]; }

// -- coordinates ---------------------------------------------------------------------------

function scale(state) {
  const [x0, y0, x1, y1] = state.bounds;
  // A margin around the world, so labels at its edge stay on the page.
  const pad = 0.05 * (Math.max(x1 - x0, y1 - y0) || 1);
  const side = (Math.max(x1 - x0, y1 - y0) || 1) + 2 * pad;
  const left = x0 - pad, bottom = y0 - pad;
  return {
    x: (x) => ((x - left) / side) * SIZE,
    y: (y) => SIZE - ((y - bottom) / side) * SIZE,
    back: (px, py) => [left + (px / SIZE) * side, bottom + ((SIZE - py) / SIZE) * side],
    x0: ((x0 - left) / side) * SIZE, y0: SIZE - ((y1 - bottom) / side) * SIZE,
    w: ((x1 - x0) / side) * SIZE, h: ((y1 - y0) / side) * SIZE,
  };
}

// -- the map -------------------------------------------------------------------------------

function mapImage(grid) {
  if (!grid) return null;
  const canvas = document.createElement('canvas');
  canvas.width = grid.width;
  canvas.height = grid.height;
  const ctx = canvas.getContext('2d');
  const image = ctx.createImageData(grid.width, grid.height);
  for (let r = 0; r < grid.height; r++) {
    for (let c = 0; c < grid.width; c++) {
      const v = grid.cells[r * grid.width + c];
      const shade = v < 0 ? 205 : Math.round(255 - (Math.min(v, 100) / 100) * 220);
      const k = ((grid.height - 1 - r) * grid.width + c) * 4;   // row 0 is the bottom
      image.data[k] = image.data[k + 1] = image.data[k + 2] = shade;
      image.data[k + 3] = 255;
    }
  }
  ctx.putImageData(image, 0, 0);
  return canvas.toDataURL('image/png');
}

// The map's elements are made once and their attributes re-set at each update (the map is
// drawn several times a second; re-building it would cost the page far more).
const drawn = {layers: null, tasks: [], agents: []};

function setAttrs(node, attrs) {
  for (const [k, v] of Object.entries(attrs)) {
    const value = String(v);
    if (node.getAttribute(k) !== value) node.setAttribute(k, value);
  }
}

function setText(node, text) {
  if (node.textContent !== text) node.textContent = text;
}

function layers() {
  if (drawn.layers) return drawn.layers;
  const svg = $('map');
  const l = {world: el('rect', {class: 'world'}), image: el('image', {}), lines: el('g', {}),
             tasks: el('g', {}), agents: el('g', {})};
  for (const layer of Object.values(l)) svg.appendChild(layer);
  drawn.layers = l;
  return l;
}

function keep(list, n, parent, make) {
  while (list.length > n) list.pop().g.remove();
  while (list.length < n) {
    const item = make(list.length);
    parent.appendChild(item.g);
    list.push(item);
  }
}

function makeTask(j) {
  const g = el('g', {class: 'task', 'data-task-index': j});
  const item = {g, circle: el('circle', {}), ring: el('circle', {class: 'late-ring'}),
                label: el('text', {class: 'task-label'})};
  g.append(item.circle, item.ring, item.label);
  g.addEventListener('click', (ev) => { ev.stopPropagation(); select('task', j); });
  return item;
}

function makeAgent(i) {
  const g = el('g', {class: 'agent', 'data-agent-index': i});
  const item = {g, circle: el('circle', {r: 20}), heading: el('polygon', {class: 'heading'}),
                label: el('text', {class: 'agent-label', 'text-anchor': 'middle'})};
  g.append(item.circle, item.heading, item.label);
  g.addEventListener('click', (ev) => { ev.stopPropagation(); select('agent', i); });
  // Dragged onto a task, the robot is pinned to it (the drop is handled by the map).
  g.addEventListener('pointerdown', (ev) => { page.dragging = i; ev.preventDefault(); });
  return item;
}

function drawMap(state) {
  const s = scale(state);
  const l = layers();
  setAttrs(l.world, {x: s.x0, y: s.y0, width: s.w, height: s.h});
  if (page.mapImage && page.map) {
    const g = page.map;
    const x = s.x(g.origin[0]);
    const y = s.y(g.origin[1] + g.height * g.resolution);
    setAttrs(l.image, {href: page.mapImage, x, y, preserveAspectRatio: 'none',
                       width: s.x(g.origin[0] + g.width * g.resolution) - x,
                       height: s.y(g.origin[1]) - y, visibility: 'visible'});
  } else {
    setAttrs(l.image, {visibility: 'hidden'});
  }
  const tasks = state.tasks;
  // Lines are few: re-made each time.
  const lines = [];
  for (const a of state.agents) {
    if (a.x === null) continue;
    const colour = agentColour(a.index);
    if (a.route.length > 1) {
      const points = [[a.x, a.y], ...a.route.filter((j) => j < tasks.length)
        .map((j) => [tasks[j].x, tasks[j].y])];
      lines.push(el('polyline', {class: 'route', stroke: colour,
        points: points.map(([x, y]) => `${s.x(x)},${s.y(y)}`).join(' ')}));
    }
    for (const [j, cls] of [[a.pinned, 'pin'], [a.task, 'alloc']]) {
      if (j < 0 || j >= tasks.length) continue;
      lines.push(el('line', {class: cls, stroke: colour, x1: s.x(a.x), y1: s.y(a.y),
                             x2: s.x(tasks[j].x), y2: s.y(tasks[j].y)}));
    }
  }
  l.lines.replaceChildren(...lines);
  const radius = 16;
  keep(drawn.tasks, tasks.length, l.tasks, makeTask);
  tasks.forEach((t, j) => {
    const item = drawn.tasks[j];
    const x = s.x(t.x), y = s.y(t.y);
    item.g.classList.toggle('selected',
      Boolean(page.selected && page.selected.kind === 'task' && page.selected.index === j));
    setAttrs(item.g, {'data-status': t.status});
    setAttrs(item.circle, {cx: x, cy: y, r: radius,
                           fill: STATUS_COLOURS[t.status] || STATUS_COLOURS[0],
                           'fill-opacity': t.status === 3 ? 0.45 : 1});
    setAttrs(item.ring, {cx: x, cy: y, r: radius + 8, visibility: t.late ? 'visible' : 'hidden'});
    // Labels right of the task, left of it in the right third (they stay inside the map).
    const right = x < SIZE * 0.66;
    setAttrs(item.label, {x: x + (right ? 1 : -1) * (radius + 4), y: y + 7,
                          'text-anchor': right ? 'start' : 'end'});
    setText(item.label, t.name);
  });
  keep(drawn.agents, state.agents.length, l.agents, makeAgent);
  state.agents.forEach((a, i) => {
    const item = drawn.agents[i];
    if (a.x === null) {
      setAttrs(item.g, {visibility: 'hidden'});
      return;
    }
    const x = s.x(a.x), y = s.y(a.y);
    item.g.classList.toggle('selected',
      Boolean(page.selected && page.selected.kind === 'agent' && page.selected.index === i));
    setAttrs(item.g, {visibility: 'visible'});
    setAttrs(item.circle, {cx: x, cy: y, fill: agentColour(a.index)});
    // The heading: a pointer from the centre out past the rim.
    const c = Math.cos(a.yaw), sn = -Math.sin(a.yaw);
    setAttrs(item.heading, {points: [[x + c * 34, y + sn * 34], [x - sn * 9, y + c * 9],
      [x + sn * 9, y - c * 9]].map(([px, py]) => `${px.toFixed(1)},${py.toFixed(1)}`).join(' ')});
    setAttrs(item.label, {x, y: y - 30});
    setText(item.label, a.name);
  });
}

// -- panels --------------------------------------------------------------------------------

function taskName(j) {
  const t = page.state && page.state.tasks[j];
  return t ? t.name : (j >= 0 ? `task ${j}` : 'none');
}

function drawHeader(state) {
  const p = state.planner;
  const badge = $('planner');
  badge.dataset.level = p.level || '';
  setText(badge, `planner ${p.level || '?'}` + (p.message ? `: ${p.message}` : ''));
  const c = state.counts;
  setSpans($('counts'), [['done', c.done], ['open', c.open], ['in progress', c.in_progress],
                         ['cancelled', c.cancelled], ['tasks', c.tasks]]
    .map(([label, n]) => `${label} ${n}`));
  const trend = p.trend_s === null ? '' : (p.trend_s > 0.05 ? ' ↑ later' :
    (p.trend_s < -0.05 ? ' ↓ sooner' : ' → steady'));
  setSpans($('forecast'), [
    `predicted completion ${fmt(p.predicted_completion_s, 1, ' s')}${trend}`,
    `remaining ${fmt(p.predicted_remaining_s, 1, ' s')}`,
    `mission time ${fmt(p.mission_time_s, 1, ' s')}`,
    `decision p99 ${fmt(p.decision_ms_p99, 2, ' ms')}`]);
}

// Spans (or list items) kept and re-written only where their text changed: no re-layout of
// what did not change.
function setSpans(parent, texts, tag = 'span') {
  while (parent.children.length > texts.length) parent.lastChild.remove();
  while (parent.children.length < texts.length) {
    parent.appendChild(document.createElement(tag));
  }
  texts.forEach((text, k) => setText(parent.children[k], text));
}

// Rows are kept and their cells re-written: a row under the pointer is never replaced.
function syncRows(body, n, columns, onClick) {
  while (body.rows.length > n) body.deleteRow(-1);
  while (body.rows.length < n) {
    const row = body.insertRow();
    const index = body.rows.length - 1;
    for (const cls of columns) cell(row, '', cls);
    row.addEventListener('click', () => onClick(index));
  }
  return Array.from(body.rows);
}

function setCells(row, values) {
  values.forEach((value, k) => {
    if (row.cells[k].textContent !== value) row.cells[k].textContent = value;
  });
}

function drawAgents(state) {
  const rows = syncRows($('agents').tBodies[0], state.agents.length,
    ['agent-name', 'agent-task', 'agent-why', '', '', ''], (i) => select('agent', i));
  state.agents.forEach((a, i) => {
    const row = rows[i];
    row.dataset.agentIndex = a.index;
    row.classList.toggle('selected',
      Boolean(page.selected && page.selected.kind === 'agent' && page.selected.index === i));
    row.cells[0].style.color = agentColour(a.index);
    const ru = a.why.runner_up;
    setCells(row, [a.name, a.task >= 0 ? taskName(a.task) : 'none',
      (a.pinned >= 0 ? 'pinned' : a.why.why) || '–', fmt(a.why.cost, 3),
      ru === null || ru < 0 ? '–' : `${taskName(ru)} (${fmt(a.why.runner_up_cost, 3)})`,
      a.speed_factor === null ? '–' : `×${a.speed_factor.toFixed(2)}`]);
  });
}

function drawTasks(state) {
  const rows = syncRows($('tasks').tBodies[0], state.tasks.length,
    ['', 'task-name', 'status', 'task-agent', 'task-priority', 'task-deadline'],
    (j) => select('task', j));
  state.tasks.forEach((t, j) => {
    const row = rows[j];
    row.dataset.taskIndex = t.index;
    row.classList.toggle('late', Boolean(t.late));
    row.classList.toggle('selected',
      Boolean(page.selected && page.selected.kind === 'task' && page.selected.index === j));
    row.cells[2].dataset.status = t.status;
    const who = t.pinned_by >= 0 ? t.pinned_by : t.agent;
    setCells(row, [String(t.index), t.name, STATUS[t.status] || String(t.status),
      who >= 0 ? state.agents[who].name + (t.pinned_by >= 0 ? ' (pinned)' : '') : '–',
      t.priority === 1 ? '1' : String(t.priority),
      t.late ? `late: ${fmt(t.late.predicted_s, 1)} > ${fmt(t.late.deadline_s, 1)} s`
        : fmt(t.deadline_s, 1, ' s')]);
  });
  const late = $('late');
  const lateTexts = state.tasks.filter((t) => t.late).map((t) =>
    `${t.name}: predicted done at ${fmt(t.late.predicted_s, 1)} s, deadline ` +
    `${fmt(t.late.deadline_s, 1)} s`);
  setSpans(late, lateTexts.length ? lateTexts : ['none'], 'li');
  late.firstChild.classList.toggle('none', !lateTexts.length);
  const d = state.decision;
  setText($('decision'), d.decided_by
    ? `last decision: ${d.decided_by} (policy ${d.policy}, ${d.trigger})` : '');
  const refused = Object.entries(state.dashboard || {});
  setText($('refused'), refused.length
    ? 'refused requests: ' + refused.map(([k, v]) => `${k} ${v}`).join(', ') : '');
}

function fillSelect(select, options, keep) {
  // Re-filled only when the choices change: an open list is not disturbed by updates.
  const key = JSON.stringify(options);
  if (select.dataset.key === key) return;
  select.dataset.key = key;
  const before = select.value;
  select.replaceChildren();
  for (const [value, text] of options) {
    const option = document.createElement('option');
    option.value = String(value);
    option.textContent = text;
    select.appendChild(option);
  }
  if (keep && options.some(([v]) => String(v) === before)) select.value = before;
}

function drawSelection(state) {
  const sel = page.selected;
  $('task-actions').hidden = !(sel && sel.kind === 'task');
  $('agent-actions').hidden = !(sel && sel.kind === 'agent');
  fillSelect($('task-agent'), state.agents.map((a) => [a.index, a.name]), true);
  fillSelect($('agent-task'), state.tasks.filter((t) => t.status < 2)
    .map((t) => [t.index, `${t.index}: ${t.name}`]), true);
  if (!sel) {
    setText($('selection-title'), 'Select a task or a robot');
    return;
  }
  if (sel.kind === 'task') {
    const t = state.tasks[sel.index];
    if (!t) return;
    setText($('selection-title'), `Task ${t.index}: ${t.name} (${STATUS[t.status]})`);
  } else {
    const a = state.agents[sel.index];
    if (!a) return;
    setText($('selection-title'), `Robot ${a.name}`);
    const w = a.why;
    const lines = [`task: ${a.task >= 0 ? taskName(a.task) : 'none'}` +
                   (a.pinned >= 0 ? ` (pinned to ${taskName(a.pinned)})` : '')];
    if (w.why) lines.push(`why: ${w.why}, cost ${fmt(w.cost, 3)}`);
    if (w.runner_up !== null && w.runner_up >= 0) {
      lines.push(`runner-up: ${taskName(w.runner_up)}, cost ${fmt(w.runner_up_cost, 3)}`);
    }
    if (w.forbidden.length) lines.push(`forbidden: ${w.forbidden.map(taskName).join(', ')}`);
    if (a.route.length) lines.push(`route: ${a.route.map(taskName).join(' → ')}`);
    lines.push(`speed factor: ${a.speed_factor === null ? '–' : a.speed_factor.toFixed(2)}`);
    setText($('agent-why'), lines.join('\n'));
  }
}

function render() {
  const state = page.state;
  if (!state) return;
  drawHeader(state);
  drawMap(state);
  drawAgents(state);
  drawTasks(state);
  drawSelection(state);
  document.body.dataset.version = state.version;
  // When the decision drawn was made (s, the planner's clock): how far behind the page is.
  document.body.dataset.decisionTime = state.decision.time === null ? '' : state.decision.time;
}

function select(kind, index) {
  page.selected = {kind, index};
  render();
}

// -- commands ------------------------------------------------------------------------------

function showAnswer(accepted, text) {
  const answer = $('answer');
  answer.dataset.accepted = String(accepted);
  answer.textContent = text;
}

async function send(command, label) {
  const token = page.token || $('token').value;
  showAnswer('', `${label}: sent`);
  try {
    const response = await fetch('/api/command', {
      method: 'POST', headers: {'Content-Type': 'application/json', 'X-Dashboard-Token': token},
      body: JSON.stringify(command),
    });
    const body = await response.json();
    if (body.accepted) {
      showAnswer(true, `${label}: accepted` + (command.kind === 'add' ? ` (task ${body.task})`
        : ''));
    } else {
      showAnswer(false, `${label}: refused (${response.status}) ${body.reason}`);
    }
    $('answer').dataset.status = String(response.status);
  } catch (err) {
    showAnswer(false, `${label}: not sent (${err})`);
  }
}

function selectedTask() { return page.selected && page.selected.index; }

function wire() {
  $('cancel-task').addEventListener('click', () =>
    send({kind: 'cancel', task: selectedTask()}, `cancel ${taskName(selectedTask())}`));
  $('set-priority').addEventListener('click', () => {
    const value = Number($('priority-value').value);
    send({kind: 'priority', task: selectedTask(), value},
         `priority ${value} for ${taskName(selectedTask())}`);
  });
  for (const kind of ['pin', 'forbid', 'allow']) {
    $(kind).addEventListener('click', () => {
      const agent = Number($('task-agent').value);
      const name = page.state.agents[agent].name;
      send({kind: kind === 'pin' ? 'assign' : kind, agent: name, task: selectedTask()},
           `${kind} ${name} / ${taskName(selectedTask())}`);
    });
  }
  $('pin-agent').addEventListener('click', () => {
    const a = page.state.agents[page.selected.index];
    const task = Number($('agent-task').value);
    send({kind: 'assign', agent: a.name, task}, `pin ${a.name} / ${taskName(task)}`);
  });
  $('release').addEventListener('click', () => {
    const a = page.state.agents[page.selected.index];
    send({kind: 'release', agent: a.name}, `release ${a.name}`);
  });
  $('add-mode').addEventListener('click', () => {
    page.adding = !page.adding;
    $('add-mode').setAttribute('aria-pressed', String(page.adding));
  });
  document.addEventListener('pointerup', (ev) => {
    const i = page.dragging;
    page.dragging = null;
    if (i === null || !page.state) return;
    const under = document.elementFromPoint(ev.clientX, ev.clientY);
    const task = under && under.closest('#map g.task');
    if (!task) return;
    const j = Number(task.dataset.taskIndex);
    const name = page.state.agents[i].name;
    send({kind: 'assign', agent: name, task: j}, `pin ${name} / ${taskName(j)} (dragged)`);
  });
  $('map').addEventListener('click', (ev) => {
    if (!page.adding || !page.state) return;
    const svg = $('map');
    const point = svg.createSVGPoint();
    point.x = ev.clientX;
    point.y = ev.clientY;
    const p = point.matrixTransform(svg.getScreenCTM().inverse());
    const [x, y] = scale(page.state).back(p.x, p.y);
    page.adding = false;
    $('add-mode').setAttribute('aria-pressed', 'false');
    send({kind: 'add', x, y}, `add a task at (${x.toFixed(2)}, ${y.toFixed(2)})`);
  });
  if (!page.token) {
    $('token-box').hidden = false;
    $('token').value = sessionStorage.getItem('dashboard-token') || '';
    $('token').addEventListener('change', () =>
      sessionStorage.setItem('dashboard-token', $('token').value));
  }
}

// -- live updates --------------------------------------------------------------------------

function connect() {
  const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
  ws.addEventListener('open', () => {
    $('connection').dataset.connected = 'true';
    $('connection').textContent = 'live';
  });
  ws.addEventListener('message', (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === 'map') {
      page.map = msg.map;
      page.mapImage = mapImage(msg.map);
    } else if (msg.type === 'state') {
      page.state = msg.state;
    }
    // One drawing per frame, however many messages came since the last.
    if (!page.frame) {
      page.frame = requestAnimationFrame(() => { page.frame = 0; render(); });
    }
  });
  ws.addEventListener('close', () => {
    $('connection').dataset.connected = 'false';
    $('connection').textContent = 'reconnecting';
    setTimeout(connect, 1000);
  });
}

wire();
connect();
