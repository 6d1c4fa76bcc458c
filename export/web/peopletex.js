// peopletex.js: play an exported peopletex sprite (sprite.json + atlas pages) in WebGL2.
//
// An ES module with no dependencies and no build step. It follows the tables that
// `peopletex export` wrote from the Python runtime's playback graph (sprite.json's
// "playback" and "morph" sections), with the same few integers of state as
// peopletex.Sprite (runtime/sprite.py), so for one seed and one list of commands it shows
// the same frames and reports the same events. Drawing is runtime/renderer.py's: each frame
// pinned by its feet, sampled bilinearly by hand in premultiplied colour, and morphs by
// Beier-Neely lines (or the pair's baked flow) as shaders/batch.frag draws them.
//
//   import { loadExport, Sprite, SpriteRenderer } from "./peopletex.js";
//   const exp = await loadExport(".");              // sprite.json and its atlas pages
//   const sprite = new Sprite(exp.doc, { seed: 0, random: true });
//   const view = new SpriteRenderer(canvas, exp);   // a WebGL2 canvas
//   sprite.perform("wave");
//   sprite.update(1 / 30); view.draw(sprite.current); for (const e of sprite.pollEvents()) ...

export const ONE = 2 ** 32;          // one frame of phase (runtime/phase.py)
export const SNAP = 2 ** 12;
export const CROSS = ONE - SNAP;
export const CONTINUE = -1;          // plan values (runtime/graph.py)
export const UNREACHABLE = -2;
export const WRAP = -3;
export const DISSOLVE = -2;

const MASK64 = (1n << 64n) - 1n;
const GOLDEN = 0x9E3779B97F4A7C15n;
const MIX1 = 0xBF58476D1CE4E5B9n;
const MIX2 = 0x94D049BB133111EBn;

export class SpriteError extends Error {}

// Python's round() of a float: halves to even.
function roundHalfEven(x) {
  const f = Math.floor(x);
  const d = x - f;
  if (d > 0.5) return f + 1;
  if (d < 0.5) return f;
  return f % 2 === 0 ? f : f + 1;
}

// ------------------------------------------------------------------------------------------
// Loading

export async function loadExport(base = ".") {
  const url = (name) => new URL(name, new URL(base.endsWith("/") ? base : base + "/", document.baseURI)).href;
  const res = await fetch(url("sprite.json"));
  if (!res.ok) throw new Error(`cannot load sprite.json: HTTP ${res.status}`);
  const doc = await res.json();
  if (doc.format !== "peopletex-sprite" || doc.version !== 1) {
    throw new Error(`sprite.json is not a peopletex sprite of version 1 (format ${doc.format}, version ${doc.version})`);
  }
  const pages = [];
  for (const page of doc.atlases) {
    const r = await fetch(url(page.image));
    if (!r.ok) throw new Error(`cannot load ${page.image}: HTTP ${r.status}`);
    // Straight alpha, exactly as stored: no premultiplication, no colour conversion.
    pages.push(await createImageBitmap(await r.blob(), { premultiplyAlpha: "none", colorSpaceConversion: "none" }));
  }
  // The asset's morph flows (sprite.json's morph.correspondence), where it has any.
  let flows = null;
  const c = doc.morph.correspondence;
  if (c) {
    const r = await fetch(url(c.file));
    if (!r.ok) throw new Error(`cannot load ${c.file}: HTTP ${r.status}`);
    const [gh, gw] = c.gridShape;
    const codes = new Int8Array(await r.arrayBuffer());
    if (codes.length !== c.pairs.length * 2 * gh * gw * 2) throw new Error(`${c.file} holds ${codes.length} codes, not the ${c.pairs.length} pairs' grids`);
    if (c.scales.length !== c.pairs.length) throw new Error(`sprite.json holds ${c.scales.length} flow scales, not one per pair (${c.pairs.length})`);
    flows = { codes, scales: c.scales, gh, gw, boxes: c.boxes, index: new Map(c.pairs.map(([a, b, m], i) => [a + "," + b + "," + m, i])) };
  }
  return { doc, pages, flows };
}

// ------------------------------------------------------------------------------------------
// The sprite: runtime/sprite.py's rules over the exported tables

export class Sprite {
  constructor(doc, { seed = 0, random = false, timeScale = 1.0, maxEvents = 1024, startFrame = null } = {}) {
    const pb = doc.playback;
    this.doc = doc;
    this.k = pb.settings.morphFrames;
    this.exitTime = pb.settings.exitTime;
    this.maxPending = pb.settings.maxPending;
    this.maxEvents = maxEvents;
    this.sourceStart = doc.sourceStart;
    this.fps = doc.fps;
    this.forks = pb.forks;
    this.idle = pb.idle;
    this.segEnd = pb.segEnd;
    this.segStart = pb.segStart;
    this.wrapDst = pb.wrapDst;
    this.wrapStart = pb.wrapStart;
    this.actions = pb.actions.map((a) => a.name);
    this.actionIndex = new Map(this.actions.map((n, i) => [n, i]));
    this.plan = pb.actions.map((a) => a.plan);
    this.steady = pb.actions.map((a) => a.steadyPlan);
    this.firstStart = pb.actions.map((a) => a.firstStart);
    this.endAt = pb.actions.map((a) => new Map(a.endAt.map(([s, e]) => [s, e])));
    this.mirrorAt = new Map(pb.mirrorAt.map(([u, f]) => [u, f]));
    this.turnPlan = pb.turnPlan;
    this.options = pb.random.options.map((o) => (o === null ? null : [BigInt(o[0]), o[1].map(([c, ch]) => [BigInt(c), ch])]));
    this.fallback = pb.random.fallback;
    this.rootDx = doc.rootMotion ? doc.rootMotion.map((m) => m[0]) : null;
    this.rootDy = doc.rootMotion ? doc.rootMotion.map((m) => m[1]) : null;
    this.stepLines = doc.morph.stepLines.map((steps) => new Map(steps.map(([a, b, l]) => [a + "," + b, l])));
    this.onEvent = null;
    this.events = [];
    this.eventsDropped = 0;
    this.random = !!random;
    this.timeScale = timeScale;
    this.rng = BigInt.asUintN(64, BigInt(seed));
    this.motionDx = 0.0;
    this.motionDy = 0.0;
    this.facing = 1;
    this.turnTo = 0;
    this.holdFacing = 0;
    this.phase = 0;
    this.clock = 0.0;
    this.paused = false;
    this.updateRate = this.phaseRate;
    const start = startFrame === null ? pb.startFrame : startFrame;
    if (!(Number.isInteger(start) && start >= 0 && start < doc.frameCount && this.segStart[start] >= 0)) {
      throw new SpriteError(`startFrame ${start} is outside the playable graph`);
    }
    this.frame = start;
    this.morphStep = -1;
    this.aFirst = this.aLast = this.bBase = this.bFloor = 0;
    this.join = 0;
    this.action = -1;
    this.occStart = this.occEnd = this.releaseFrame = 0;
    this.protected = true;
    this.pending = [];
    this.target = -1;
  }

  get phaseRate() { return this.fps * this.timeScale * ONE; }

  // -- what is on screen

  get current() {
    const step = this.morphStep;
    if (step < 0) return { frame: this.frame, mirrored: this.facing < 0 };
    const a = Math.min(this.aFirst + step, this.aLast);
    const b = this.frame;
    const t = (step + 1) / (this.k + 1);
    const join = this.join;
    if (join < 0) return { frameA: a, frameB: b, t, lines: [], mirrored: this.facing < 0, mirrorB: false };
    const lines = this.stepLines[join].get(a + "," + b);
    if (lines === undefined) throw new SpriteError(`sprite.json has no lines for the morph step ${a} -> ${b} of fork ${join}`);
    const mirror = this.forks[join].mirror;
    return { frameA: a, frameB: b, t, lines, mirrored: (mirror ? -this.facing : this.facing) < 0, mirrorB: mirror };
  }

  get currentAction() { return this.action >= 0 ? this.actions[this.action] : null; }
  get pendingActions() { return this.pending.map((a) => this.actions[a]); }
  get rootMotion() { return [this.motionDx, this.motionDy]; }
  get time() { return this.clock; }
  get inTransition() { return this.morphStep >= 0; }

  // -- commands

  actionId(name) {
    const a = this.actionIndex.get(name);
    if (a === undefined) throw new SpriteError(`unknown action ${JSON.stringify(name)}; this sprite knows ${this.actions.join(", ") || "none"}`);
    if (this.firstStart[a] < 0) throw new SpriteError(`action ${JSON.stringify(name)} has no occurrence inside the playable footage`);
    return a;
  }

  perform(name, { queue = false, facing = null } = {}) {
    const a = this.actionId(name);
    if (facing !== null) {
      if (queue && this.pending.length) throw new SpriteError("perform(queue, facing) with actions pending: facing applies to the next action to start");
      this.face(facing);
    }
    if (queue) {
      if (this.pending.length >= this.maxPending) throw new SpriteError(`cannot queue ${name}: ${this.maxPending} actions are already pending`);
      this.pending.push(a);
      if (facing !== null) this.holdFacing = facing;
    } else {
      this.pending = [a];
      this.holdFacing = facing === null ? 0 : facing;
      if (this.action >= 0) this.protected = false;
    }
    this.target = this.pending[0];
  }

  face(direction) {
    if (direction !== 1 && direction !== -1) throw new SpriteError(`face() takes +1 or -1, got ${direction}`);
    this.turnTo = direction === this.facing ? 0 : direction;
    if (this.holdFacing) this.holdFacing = direction;
  }

  cancel() {
    this.pending = [];
    this.target = -1;
    this.holdFacing = 0;
    this.protected = true;
  }

  pause() { this.paused = true; }
  resume() { this.paused = false; }

  pollEvents() {
    const out = this.events;
    this.events = [];
    return out;
  }

  // -- time

  update(dt) {
    if (!(typeof dt === "number" && dt >= 0 && Number.isFinite(dt))) throw new SpriteError(`dt must be a finite number of seconds >= 0, got ${dt}`);
    this.motionDx = this.motionDy = 0.0;
    if (this.paused) return;
    const rate = this.phaseRate;
    this.clock += dt;
    let phase = this.phase + roundHalfEven(dt * rate);
    if (phase < CROSS) {
      this.phase = phase;
      return;
    }
    this.updateRate = rate;
    while (phase >= CROSS) {
      phase -= ONE;
      this.phase = phase;
      this._tick();
      if (this.onEvent !== null && this.events.length) {
        const evs = this.events;
        this.events = [];
        for (const e of evs) this.onEvent(e);
        if (this.paused) {
          this.clock -= this.phase / this.updateRate;
          this.phase = 0;
          return;
        }
      }
    }
    this.phase = phase;
  }

  _facingA() {
    const j = this.join;
    return j >= 0 && this.forks[j].mirror ? -this.facing : this.facing;
  }

  _draw(opt) {
    const s = (this.rng + GOLDEN) & MASK64;
    this.rng = s;
    let z = ((s ^ (s >> 30n)) * MIX1) & MASK64;
    z = ((z ^ (z >> 27n)) * MIX2) & MASK64;
    const r = ((z ^ (z >> 31n)) * opt[0]) >> 64n;
    let c = null;
    for (const [cum, choice] of opt[1]) {
      c = choice;
      if (r < cum) break;
    }
    return c;
  }

  _tick() {
    const p = this.frame;
    let step = this.morphStep;
    const rx = this.rootDx, ry = this.rootDy;
    let q, launched;
    if (step >= 0 && step < this.k - 1) {
      step += 1;
      this.morphStep = step;
      q = this.bBase + step;
      if (rx !== null) {
        const t = (step + 1) / (this.k + 1);
        const a = this.aFirst + step;
        if (a <= this.aLast) {
          this.motionDx += (1.0 - t) * this._facingA() * rx[a];
          this.motionDy += (1.0 - t) * ry[a];
        }
        if (q > p && q > this.bFloor) {
          this.motionDx += t * this.facing * rx[q];
          this.motionDy += t * ry[q];
        }
      }
      if (q <= p) return;
      this.frame = q;
      launched = false;
    } else {
      let c;
      const tp = this.turnPlan;
      if (this.action >= 0 && this.protected && p < this.releaseFrame) {
        c = CONTINUE;
      } else if (this.turnTo && (this.mirrorAt.has(p) || (tp !== null && tp[p] !== UNREACHABLE))) {
        c = this.mirrorAt.has(p) ? this.mirrorAt.get(p)[0] : tp[p];
      } else if (this.target >= 0) {
        c = this.plan[this.target][p];
        if (this.holdFacing) {
          const steady = this.steady[this.target][p];
          if (steady !== UNREACHABLE) c = steady;
          else this.holdFacing = 0;
        }
      } else if (this.random) {
        const opt = this.options[p];
        c = opt === null ? this.fallback[p] : this._draw(opt);
      } else {
        c = this.idle[p];
      }
      if (c === CONTINUE) {
        q = p + 1;
        this.frame = q;
        this.morphStep = -1;
        if (rx !== null) {
          this.motionDx += this.facing * rx[q];
          this.motionDy += ry[q];
        }
        if (this.action < 0 && this.target < 0) return;
        launched = false;
      } else {
        q = this._launch(c, p);
        launched = true;
        if (rx !== null && p + 1 <= this.aLast) {
          const t = 1.0 - 1.0 / (this.k + 1);
          this.motionDx += t * this._facingA() * rx[p + 1];
          this.motionDy += t * ry[p + 1];
        }
      }
    }
    if (this.action >= 0) {
      if (launched) this._endAction(p >= this.releaseFrame ? "finished" : "interrupted", q);
      else if (p === this.occEnd - 1) this._endAction("finished", q);
    }
    if (launched) this._emitTransition(q);
    const t = this.target;
    const tp = this.turnPlan;
    if (t >= 0 && (this.action < 0 || !this.protected)
        && !(this.holdFacing && this.turnTo && tp !== null && tp[q] !== UNREACHABLE)) {
      const e = this.endAt[t].get(q);
      if (e) {
        if (this.action >= 0) this._endAction(p >= this.releaseFrame ? "finished" : "interrupted", q);
        this.pending.shift();
        this.target = this.pending.length ? this.pending[0] : -1;
        this.holdFacing = 0;
        this.action = t;
        this.occStart = q;
        this.occEnd = e;
        this.releaseFrame = this._releaseFrameOf(q, e);
        this.protected = true;
        this._emit("started", t, q);
      }
    }
  }

  _launch(c, p) {
    let aLast, dst, bFloor;
    if (c >= 0) {
      const f = this.forks[c];
      aLast = f.src;
      dst = f.dst;
      bFloor = f.bstart;
    } else if (c === WRAP) {
      aLast = this.segEnd[p] - 1;
      dst = this.wrapDst;
      bFloor = this.wrapStart;
    } else {
      aLast = this.segEnd[p] - 1;
      dst = this.firstStart[this.target];
      bFloor = this.segStart[dst];
    }
    this.join = c;
    if (c >= 0 && this.forks[c].mirror) {
      this.facing = -this.facing;
      if (this.turnTo === this.facing) this.turnTo = 0;
    }
    this.aFirst = p + 1;
    this.aLast = aLast;
    const base = dst - this.k;
    this.bBase = base;
    this.bFloor = bFloor;
    this.morphStep = 0;
    const q = base > bFloor ? base : bFloor;
    this.frame = q;
    return q;
  }

  _releaseFrameOf(s, e) {
    const r = s - 1 + Math.ceil(this.exitTime * (e - s));
    return Math.min(Math.max(r, s), e - 1);
  }

  _endAction(kind, q) {
    const a = this.action;
    this.action = -1;
    this.protected = true;
    this._emit(kind, a, q);
  }

  _now() { return this.clock - this.phase / this.updateRate; }

  _emit(kind, a, q) {
    this._push({ kind, action: this.actions[a], frame: this.sourceStart + q, time: this._now(),
                 src: null, dst: null, cost: null, via: null });
  }

  _emitTransition(q) {
    const c = this.join;
    const ss = this.sourceStart;
    const dst = this.bBase + this.k;
    let ev;
    if (c >= 0) {
      const f = this.forks[c];
      ev = { kind: "transition", action: null, frame: ss + q, time: this._now(), src: ss + f.src, dst: ss + f.dst,
             cost: f.cost, via: f.kind };
    } else {
      ev = { kind: "transition", action: null, frame: ss + q, time: this._now(), src: ss + this.aLast, dst: ss + dst,
             cost: null, via: c === WRAP ? "wrap" : "dissolve" };
    }
    this._push(ev);
  }

  _push(ev) {
    if (this.onEvent === null && this.events.length >= this.maxEvents) {
      if (!this.maxEvents) return;
      this.events.shift();
      this.eventsDropped += 1;
    }
    this.events.push(ev);
  }
}

// ------------------------------------------------------------------------------------------
// Drawing: runtime/renderer.py's placement, shaders/batch.frag's sampling

const VERT = `#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}`;

// Shared by both programs: the point under this fragment relative to the feet, and bilinear
// sampling of a crop held in an atlas page (shaders/bilinear.glsl: texels outside the crop are
// transparent, each texel premultiplied before the interpolation).
const COMMON = `#version 300 es
precision highp float;
precision highp int;
uniform vec2 u_target;   // canvas width, height
uniform vec4 u_place;    // feet at x, y (pixels, y down), scale, flip sign
out vec4 f_color;

vec2 local_point() {
  vec2 px = vec2(gl_FragCoord.x, u_target.y - gl_FragCoord.y);
  vec2 d = (px - u_place.xy) / u_place.z;
  return vec2(u_place.w * d.x, d.y);
}

vec4 fetch_texel(sampler2D page, ivec2 p, ivec4 region) {
  if (p.x < 0 || p.y < 0 || p.x >= region.z || p.y >= region.w) return vec4(0.0);
  vec4 t = texelFetch(page, region.xy + p, 0);
  return vec4(t.rgb * t.a, t.a);
}

vec4 sample_bilinear(sampler2D page, vec2 c, ivec4 region) {
  if (c.x <= -1.0 || c.y <= -1.0 || c.x >= float(region.z) + 1.0 || c.y >= float(region.w) + 1.0) return vec4(0.0);
  vec2 f = c - 0.5;
  vec2 f0 = floor(f);
  vec2 w = f - f0;
  ivec2 p = ivec2(f0);
  vec4 top = mix(fetch_texel(page, p, region), fetch_texel(page, p + ivec2(1, 0), region), w.x);
  vec4 bottom = mix(fetch_texel(page, p + ivec2(0, 1), region), fetch_texel(page, p + ivec2(1, 1), region), w.x);
  return mix(top, bottom, w.y);
}
`;

const FRAME_FRAG = COMMON + `
uniform sampler2D u_page;
uniform vec4 u_crop;      // crop top-left relative to the feet (source pixels), atlas texels per source pixel x, y
uniform ivec4 u_region;   // the crop's rectangle in the page (atlas pixels)
void main() {
  vec2 c = (local_point() - u_crop.xy) * u_crop.zw;
  f_color = sample_bilinear(u_page, c, u_region);
}`;

// A morph step drawn with its pair's flow instead of lines (tests/reference_flow_morph.py): X
// samples frame a at X - t F_ab(X) and frame b at X - (1 - t) F_ba(X), F read bilinearly at the
// grid's cell centres over its box, clamped to the edge cells. The two grids are rows 0..GH-1
// (a to b) and GH..2GH-1 (b to a) of u_flow.
const FLOW_FRAG = COMMON + `
uniform sampler2D u_page_a;
uniform sampler2D u_page_b;
uniform highp sampler2D u_flow;
uniform vec4 u_crops;
uniform vec4 u_texels;
uniform ivec4 u_region_a;
uniform ivec4 u_region_b;
uniform vec3 u_blend;
uniform vec4 u_box;       // the grids' box relative to the feet (x0, y0, x1, y1)
uniform ivec2 u_grid;     // columns, rows
vec2 cell(int i, int j, int d) { return texelFetch(u_flow, ivec2(i, j + d * u_grid.y), 0).xy; }
vec2 flow_at(vec2 X, int d) {
  float gw = float(u_grid.x), gh = float(u_grid.y);
  float u = clamp((X.x - u_box.x) / (u_box.z - u_box.x) * gw - 0.5, 0.0, gw - 1.0);
  float v = clamp((X.y - u_box.y) / (u_box.w - u_box.y) * gh - 0.5, 0.0, gh - 1.0);
  int i0 = min(int(floor(u)), u_grid.x - 2);
  int j0 = min(int(floor(v)), u_grid.y - 2);
  float fu = u - float(i0), fv = v - float(j0);
  vec2 top = mix(cell(i0, j0, d), cell(i0 + 1, j0, d), fu);
  vec2 bottom = mix(cell(i0, j0 + 1, d), cell(i0 + 1, j0 + 1, d), fu);
  return mix(top, bottom, fv);
}
void main() {
  vec2 X = local_point();
  float t = u_blend.x;
  vec2 Sa = X - t * flow_at(X, 0);
  vec2 Sb = X - (1.0 - t) * flow_at(X, 1);
  vec4 A = sample_bilinear(u_page_a, (Sa - u_crops.xy) * u_texels.xy, u_region_a);
  vec4 B = sample_bilinear(u_page_b, (vec2(u_blend.z * Sb.x, Sb.y) - u_crops.zw) * u_texels.zw, u_region_b);
  f_color = (1.0 - t) * A + t * B;
}`;

const MAX_LINES = 64;
const MORPH_FRAG = COMMON + `
uniform sampler2D u_page_a;
uniform sampler2D u_page_b;
uniform vec4 u_crops;     // frame a's and b's crop top-left relative to its feet (ax, ay, bx, by)
uniform vec4 u_texels;    // atlas texels per source pixel: a x, y, b x, y
uniform ivec4 u_region_a;
uniform ivec4 u_region_b;
uniform vec3 u_blend;     // t, unused, -1 where frame b is its mirror image about its feet
uniform vec3 u_weights;   // Beier-Neely a, b, p
uniform vec4 u_rect;      // the morph's quad relative to the feet: nothing is drawn outside it
uniform int u_count;
uniform vec4 u_lines[${3 * MAX_LINES}];  // per pair: the in-between line, the line in a, in b
void main() {
  vec2 X = local_point();
  if (X.x < u_rect.x || X.y < u_rect.y || X.x > u_rect.z || X.y > u_rect.w) discard;
  vec2 sum_a = vec2(0.0);
  vec2 sum_b = vec2(0.0);
  float sum_w = 0.0;
  for (int i = 0; i < ${MAX_LINES}; ++i) {
    if (i >= u_count) break;
    vec4 mid = u_lines[3 * i];
    vec4 la = u_lines[3 * i + 1];
    vec4 lb = u_lines[3 * i + 2];
    vec2 E = mid.zw - mid.xy;
    vec2 Ea = la.zw - la.xy;
    vec2 Eb = lb.zw - lb.xy;
    float len = length(E);
    float len_p = u_weights.z == 0.5 ? sqrt(len) : pow(len, u_weights.z);
    vec2 Q = mid.zw;
    vec2 R = X - mid.xy;
    float u = dot(R, E) / (len * len);
    float v = dot(R, vec2(-E.y, E.x)) / len;
    vec2 Xa = la.xy + u * Ea + v * vec2(-Ea.y, Ea.x) / length(Ea);
    vec2 Xb = lb.xy + u * Eb + v * vec2(-Eb.y, Eb.x) / length(Eb);
    float dist = u < 0.0 ? length(R) : (u > 1.0 ? length(X - Q) : abs(v));
    float kw = len_p / (u_weights.x + dist);
    float w = u_weights.y == 2.0 ? kw * kw : pow(kw, u_weights.y);
    sum_a += w * (Xa - X);
    sum_b += w * (Xb - X);
    sum_w += w;
  }
  vec2 Sa = X;
  vec2 Sb = X;
  if (sum_w > 0.0) {
    Sa += sum_a / sum_w;
    Sb += sum_b / sum_w;
  }
  float t = u_blend.x;
  vec4 A = sample_bilinear(u_page_a, (Sa - u_crops.xy) * u_texels.xy, u_region_a);
  vec4 B = sample_bilinear(u_page_b, (vec2(u_blend.z * Sb.x, Sb.y) - u_crops.zw) * u_texels.zw, u_region_b);
  f_color = (1.0 - t) * A + t * B;
}`;

function compile(gl, vs, fs) {
  const prog = gl.createProgram();
  for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const sh = gl.createShader(type);
    gl.shaderSource(sh, src);
    gl.compileShader(sh);
    if (!gl.getShaderParameter(sh, gl.COMPILE_STATUS)) throw new Error("shader: " + gl.getShaderInfoLog(sh));
    gl.attachShader(prog, sh);
  }
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error("program: " + gl.getProgramInfoLog(prog));
  const loc = {};
  const n = gl.getProgramParameter(prog, gl.ACTIVE_UNIFORMS);
  for (let i = 0; i < n; i++) {
    const name = gl.getActiveUniform(prog, i).name.replace(/\[0\]$/, "");
    loc[name] = gl.getUniformLocation(prog, name);
  }
  return { prog, loc };
}

// Where runtime/stage.py's stage_for stands a sprite in a canvas of this size.
export function stageFor(doc, width, height) {
  const sw = doc.sourceSize.w, sh = doc.sourceSize.h;
  const scale = Math.min(width / sw, height / sh);
  return { x: width / 2.0, y: (height - sh * scale) / 2.0 + doc.stage.feetY * scale, scale };
}

export class SpriteRenderer {
  // options.flows: draw a morph step whose pair has a baked flow with it (sprite.json's
  // morph.correspondence) instead of its lines; on by default, as peopletex render draws them
  // (false: every step with its lines, as Renderer(use_flows=False)).
  constructor(canvas, exp, { flows = true } = {}) {
    const gl = canvas.getContext("webgl2", { alpha: true, premultipliedAlpha: true, antialias: false,
                                             preserveDrawingBuffer: true, depth: false, stencil: false });
    if (!gl) throw new Error("this browser gives no WebGL2 context");
    this.gl = gl;
    this.canvas = canvas;
    this.doc = exp.doc;
    this.frameProg = compile(gl, VERT, FRAME_FRAG);
    this.morphProg = compile(gl, VERT, MORPH_FRAG);
    this.vao = gl.createVertexArray();
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    this.flows = flows && exp.flows ? exp.flows : null;
    if (this.flows) {
      this.flowProg = compile(gl, VERT, FLOW_FRAG);
      this.flowTexture = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, this.flowTexture);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    }
    this.textures = exp.pages.map((img) => {
      const tex = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, img);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
      return tex;
    });
  }

  // The frame's crop relative to its feet (source pixels), its atlas region and texels per pixel.
  _frame(i) {
    const d = this.doc;
    const [x, y, w, h] = d.placement[i];
    const r = d.atlasRegion[i];
    if (r === null || w === 0 || h === 0) return null;
    const feet = d.anchors[i];
    return { x: x - feet[2], y: y - feet[3], w, h, page: r[0], region: [r[1], r[2], r[3], r[4]], sx: r[3] / w, sy: r[4] / h,
             fx: feet[2], fy: feet[3] };
  }

  // Draw one view (Sprite.current) over the background colour (straight RGBA in 0..1).
  draw(view, background = [0, 0, 0, 0], stage = null) {
    const gl = this.gl;
    const W = this.canvas.width, H = this.canvas.height;
    const st = stage || stageFor(this.doc, W, H);
    gl.viewport(0, 0, W, H);
    const [r, g, b, a] = background;
    gl.clearColor(r * a, g * a, b * a, a);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.blendEquation(gl.FUNC_ADD);
    gl.bindVertexArray(this.vao);
    if (view.frame !== undefined) this._drawFrame(view, st);
    else if (view.t <= 0.0) this._drawFrame({ frame: view.frameA, mirrored: view.mirrored }, st);
    else if (view.t >= 1.0) this._drawFrame({ frame: view.frameB, mirrored: view.mirrored !== view.mirrorB }, st);
    else this._drawMorph(view, st);
  }

  _drawFrame(view, st) {
    const f = this._frame(view.frame);
    if (f === null) return;
    const gl = this.gl;
    const { prog, loc } = this.frameProg;
    gl.useProgram(prog);
    gl.uniform2f(loc.u_target, this.canvas.width, this.canvas.height);
    gl.uniform4f(loc.u_place, st.x, st.y, st.scale, view.mirrored ? -1.0 : 1.0);
    gl.uniform4f(loc.u_crop, f.x, f.y, f.sx, f.sy);
    gl.uniform4i(loc.u_region, ...f.region);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.textures[f.page]);
    gl.uniform1i(loc.u_page, 0);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // The row of view's frame pair among the flows, or -1 (none, or flows not in use).
  flowRow(view) {
    if (!this.flows) return -1;
    const i = this.flows.index.get(view.frameA + "," + view.frameB + "," + (view.mirrorB ? 1 : 0));
    return i === undefined ? -1 : i;
  }

  _drawMorph(view, st) {
    const row = this.flowRow(view);
    if (row >= 0) return this._drawFlowMorph(view, st, row);
    const d = this.doc;
    const m = d.morph;
    const fa = this._frame(view.frameA), fb = this._frame(view.frameB);
    const framed = [];
    if (fa !== null) framed.push([fa.x, fa.y, fa.x + fa.w, fa.y + fa.h]);
    if (fb !== null) framed.push(view.mirrorB ? [-(fb.x + fb.w), fb.y, -fb.x, fb.y + fb.h] : [fb.x, fb.y, fb.x + fb.w, fb.y + fb.h]);
    if (!framed.length) return;
    // runtime/renderer.py's placed_pairs: lines relative to each frame's feet, blended at t,
    // pairs with a line shorter than minLineLength left out.
    // (a frame without pixels has no feet: its lines come out NaN and are left out, as in Python)
    const none4 = [NaN, NaN, NaN, NaN];
    const ta = d.anchors[view.frameA] || none4, tb = d.anchors[view.frameB] || none4;
    const t = view.t, u = 1.0 - t;
    const flat = [];
    const mids = [];
    const len = (l) => Math.hypot(l[2] - l[0], l[3] - l[1]);
    for (const [ax0, ay0, ax1, ay1, bx0, by0, bx1, by1] of view.lines) {
      const la = [ax0 - ta[2], ay0 - ta[3], ax1 - ta[2], ay1 - ta[3]];
      const lb = [bx0 - tb[2], by0 - tb[3], bx1 - tb[2], by1 - tb[3]];
      const mid = la.map((v, k) => u * v + t * lb[k]);
      if (len(la) >= m.minLineLength && len(lb) >= m.minLineLength && len(mid) >= m.minLineLength) {
        flat.push(...mid, ...la, ...lb);
        mids.push(mid);
      }
    }
    if (mids.length > MAX_LINES) throw new Error(`a morph with ${mids.length} line pairs; the player takes at most ${MAX_LINES}`);
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const bx of framed) { x0 = Math.min(x0, bx[0]); y0 = Math.min(y0, bx[1]); x1 = Math.max(x1, bx[2]); y1 = Math.max(y1, bx[3]); }
    for (const l of mids) {
      x0 = Math.min(x0, l[0], l[2]); y0 = Math.min(y0, l[1], l[3]);
      x1 = Math.max(x1, l[0], l[2]); y1 = Math.max(y1, l[1], l[3]);
    }
    const mg = 1.0 + m.margin * Math.max(x1 - x0, y1 - y0);
    const gl = this.gl;
    const { prog, loc } = this.morphProg;
    gl.useProgram(prog);
    gl.uniform2f(loc.u_target, this.canvas.width, this.canvas.height);
    gl.uniform4f(loc.u_place, st.x, st.y, st.scale, view.mirrored ? -1.0 : 1.0);
    gl.uniform4f(loc.u_rect, x0 - mg, y0 - mg, x1 + mg, y1 + mg);
    const none = { x: 0, y: 0, sx: 1, sy: 1, page: 0, region: [0, 0, 0, 0] };
    const A = fa || none, B = fb || none;
    gl.uniform4f(loc.u_crops, A.x, A.y, B.x, B.y);
    gl.uniform4f(loc.u_texels, A.sx, A.sy, B.sx, B.sy);
    gl.uniform4i(loc.u_region_a, ...A.region);
    gl.uniform4i(loc.u_region_b, ...B.region);
    gl.uniform3f(loc.u_blend, t, 1.0, view.mirrorB ? -1.0 : 1.0);
    gl.uniform3f(loc.u_weights, m.a, m.b, m.p);
    gl.uniform1i(loc.u_count, mids.length);
    if (flat.length) gl.uniform4fv(loc.u_lines, new Float32Array(flat));
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.textures[A.page]);
    gl.uniform1i(loc.u_page_a, 0);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, this.textures[B.page]);
    gl.uniform1i(loc.u_page_b, 1);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  _drawFlowMorph(view, st, row) {
    const gl = this.gl;
    const { gh, gw, codes, scales, boxes } = this.flows;
    const half = gh * gw * 2, n = 2 * half;
    // the pair's two grids, each its codes times its scale (float32, as the asset's reader makes them)
    const data = new Float32Array(n);
    for (let d = 0; d < 2; d++) {
      const s = Math.fround(scales[row][d]), base = row * n + d * half;
      for (let k = 0; k < half; k++) data[d * half + k] = Math.fround(codes[base + k] * s);
    }
    gl.activeTexture(gl.TEXTURE2);
    gl.bindTexture(gl.TEXTURE_2D, this.flowTexture);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RG32F, gw, 2 * gh, 0, gl.RG, gl.FLOAT, data);
    const none = { x: 0, y: 0, sx: 1, sy: 1, page: 0, region: [0, 0, 0, 0] };
    const A = this._frame(view.frameA) || none, B = this._frame(view.frameB) || none;
    const { prog, loc } = this.flowProg;
    gl.useProgram(prog);
    gl.uniform2f(loc.u_target, this.canvas.width, this.canvas.height);
    gl.uniform4f(loc.u_place, st.x, st.y, st.scale, view.mirrored ? -1.0 : 1.0);
    gl.uniform4f(loc.u_crops, A.x, A.y, B.x, B.y);
    gl.uniform4f(loc.u_texels, A.sx, A.sy, B.sx, B.sy);
    gl.uniform4i(loc.u_region_a, ...A.region);
    gl.uniform4i(loc.u_region_b, ...B.region);
    gl.uniform3f(loc.u_blend, view.t, 1.0, view.mirrorB ? -1.0 : 1.0);
    gl.uniform4f(loc.u_box, ...boxes[row]);
    gl.uniform2i(loc.u_grid, gw, gh);
    gl.uniform1i(loc.u_flow, 2);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.textures[A.page]);
    gl.uniform1i(loc.u_page_a, 0);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, this.textures[B.page]);
    gl.uniform1i(loc.u_page_b, 1);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // The canvas's pixels, premultiplied RGBA bytes, top row first.
  readPixels() {
    const gl = this.gl;
    const W = this.canvas.width, H = this.canvas.height;
    const buf = new Uint8Array(W * H * 4);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, buf);
    const out = new Uint8Array(W * H * 4);
    for (let y = 0; y < H; y++) out.set(buf.subarray((H - 1 - y) * W * 4, (H - y) * W * 4), y * W * 4);
    return out;
  }
}
