// swarmshow view: decodes the embedded scene (docs/viewer.md, src/view/encode.rs) and
// plays it in a small WebGL2 renderer: drones as shaded round point sprites, ghosts as
// rings, lines for the grid, box, obstacles, leader path, close pairs and drift; an
// orbit camera. Charts are a 2D canvas. Everything is in this file; nothing is loaded.
"use strict";
(function () {
  const SV = (window.swarmView = { ready: false, error: null });
  const $ = (id) => document.getElementById(id);

  // Check bits (src/view/scene.rs `bits`), their colours and names, in priority order.
  const CHECKS = [
    [1, [1.0, 0.15, 0.15], "min distance"],
    [2, [1.0, 0.55, 0.0], "altitude"],
    [4, [1.0, 0.2, 1.0], "horizontal speed"],
    [8, [0.2, 0.9, 1.0], "climb"],
    [16, [0.35, 0.55, 1.0], "descent"],
    [32, [1.0, 1.0, 0.2], "acceleration"],
  ];
  const EVENT_COLOURS = {
    fault: "#ff9d2e", drone_lost: "#ff4040", spare_takeover: "#5fe07a",
    graph_change: "#8a96aa", drone_proximity: "#ff4fd8", obstacle_proximity: "#ff4fd8",
    perception_truncated: "#8a96aa", failsafe: "#ff3dff",
  };
  // Failsafe actions (msg::failsafe::ACTION_*) the page marks with a ring: hold, land,
  // return, landed (`continue` is reported and flies on). The ring's colour.
  const FAILSAFE_MARKED = new Set([2, 3, 4, 5]);
  const FAILSAFE_RGB = [1.0, 0.24, 1.0];

  // ---------------------------------------------------------------- data
  function fromBase64(text) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text);
    const out = new Uint8Array(Math.floor((text.length * 3) / 4));
    let n = 0;
    const CH = 1 << 20; // a multiple of 4 characters
    for (let i = 0; i < text.length; i += CH) {
      const s = atob(text.slice(i, i + CH));
      for (let j = 0; j < s.length; j++) out[n++] = s.charCodeAt(j);
    }
    return out.subarray(0, n);
  }

  async function inflate(bytes) {
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate-raw"));
    return await new Response(stream).arrayBuffer();
  }

  function parse(buf) {
    const u8 = new Uint8Array(buf);
    const magic = "SWVIEW1\0";
    for (let i = 0; i < 8; i++) {
      if (u8[i] !== magic.charCodeAt(i)) throw new Error("not a swarmshow view blob");
    }
    const len = new DataView(buf).getUint32(8, true);
    const H = JSON.parse(new TextDecoder().decode(u8.subarray(12, 12 + len)));
    const start = Math.ceil((12 + len) / 4) * 4;
    const sec = (name, Type) => {
      const s = H.sections[name];
      if (!s) return null;
      return new Type(buf, start + s.offset, s.bytes / Type.BYTES_PER_ELEMENT);
    };
    const D = {
      H, n: H.drones, frames: H.frames,
      times: H.times_ms.map((ms) => ms / 1000),
      pos: sec("positions", Uint16Array), ghost: sec("ghosts", Uint16Array),
      col: sec("colours", Uint8Array),
      flagIndex: sec("flag_index", Uint32Array), flagDrone: sec("flag_drone", Uint32Array),
      flagBits: sec("flag_bits", Uint8Array),
      pairIndex: sec("pair_index", Uint32Array), pairIJ: sec("pair_ij", Uint32Array),
    };
    undoPositions(D.pos, D.frames, 3 * D.n);
    if (D.ghost) undoPositions(D.ghost, D.frames, 3 * D.n);
    const m = 3 * D.n;
    for (let k = 1; k < D.frames; k++) {
      const a = k * m, b = a - m;
      for (let j = 0; j < m; j++) D.col[a + j] += D.col[b + j]; // wraps mod 256
    }
    return D;
  }

  // Frame 0 absolute, frame 1 first difference, then second differences (mod 2^16).
  function undoPositions(P, frames, m) {
    if (frames > 1) for (let j = 0; j < m; j++) P[m + j] += P[j];
    for (let k = 2; k < frames; k++) {
      const a = k * m, b = a - m, c = b - m;
      for (let j = 0; j < m; j++) P[a + j] = P[a + j] + 2 * P[b + j] - P[c + j];
    }
  }

  // ---------------------------------------------------------------- math
  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
    return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0];
  }
  function lookAt(e, t, up) {
    let zx = e[0] - t[0], zy = e[1] - t[1], zz = e[2] - t[2];
    let l = Math.hypot(zx, zy, zz); zx /= l; zy /= l; zz /= l;
    let xx = up[1] * zz - up[2] * zy, xy = up[2] * zx - up[0] * zz, xz = up[0] * zy - up[1] * zx;
    l = Math.hypot(xx, xy, xz) || 1; xx /= l; xy /= l; xz /= l;
    const yx = zy * xz - zz * xy, yy = zz * xx - zx * xz, yz = zx * xy - zy * xx;
    return [xx, yx, zx, 0, xy, yy, zy, 0, xz, yz, zz, 0,
      -(xx * e[0] + xy * e[1] + xz * e[2]), -(yx * e[0] + yy * e[1] + yz * e[2]),
      -(zx * e[0] + zy * e[1] + zz * e[2]), 1];
  }
  function mul(a, b) {
    const o = new Array(16);
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
    return o;
  }

  // ---------------------------------------------------------------- GL
  const POINT_VS = `#version 300 es
  in vec3 q0; in vec3 q1; in vec3 c0; in vec3 c1; in float flag;
  uniform mat4 mvp; uniform vec3 origin; uniform vec3 stp; uniform float alpha;
  uniform float radius; uniform float pxPerUnit; uniform int mode; uniform bool byCheck;
  uniform vec3 checkCol[6];
  out vec3 col; out float ring;
  void main() {
    vec3 p = origin + mix(q0, q1, alpha) * stp;
    gl_Position = mvp * vec4(p, 1.0);
    gl_PointSize = clamp(radius * pxPerUnit / gl_Position.w, 4.0, 96.0);
    col = mix(c0, c1, alpha);
    ring = 0.0;
    int f = int(flag + 0.5);
    if (byCheck && f != 0 && mode == 0) {
      for (int i = 0; i < 6; i++) { if ((f & (1 << i)) != 0) { col = checkCol[i]; ring = 1.0; break; } }
    }
  }`;
  const POINT_FS = `#version 300 es
  precision highp float; precision highp int;
  in vec3 col; in float ring; uniform int mode; out vec4 o;
  void main() {
    vec2 d = gl_PointCoord * 2.0 - 1.0;
    float r2 = dot(d, d);
    if (r2 > 1.0) discard;
    if (mode == 1) {            // ghost: a ring
      if (r2 < 0.55) discard;
      o = vec4(0.85, 0.9, 1.0, 0.55);
      return;
    }
    float nz = sqrt(1.0 - r2);
    // The centre is the LED colour itself; the edge darkens and gets a grey rim so a
    // dark (lost or unlit) drone stays visible on the dark stage.
    vec3 c = col * (0.45 + 0.55 * nz);
    vec3 h = normalize(vec3(-0.45, 0.45, 1.0));
    float spec = pow(max(dot(vec3(d.x, -d.y, nz), h), 0.0), 60.0) * 0.5;
    c += vec3(spec);
    if (r2 > 0.72) c = mix(c, ring > 0.5 ? col : vec3(0.42, 0.46, 0.55), 0.7);
    o = vec4(c, 1.0);
  }`;
  const LINE_VS = `#version 300 es
  in vec3 p; in vec4 c; uniform mat4 mvp; out vec4 col;
  void main() { gl_Position = mvp * vec4(p, 1.0); col = c; }`;
  const LINE_FS = `#version 300 es
  precision highp float; in vec4 col; out vec4 o; void main() { o = col; }`;

  function program(gl, vs, fs) {
    const sh = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, sh(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, sh(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const u = {}, a = {};
    for (let i = 0; i < gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS); i++) {
      const name = gl.getActiveUniform(p, i).name.replace(/\[0\]$/, "");
      u[name] = gl.getUniformLocation(p, name);
    }
    for (let i = 0; i < gl.getProgramParameter(p, gl.ACTIVE_ATTRIBUTES); i++) {
      const name = gl.getActiveAttrib(p, i).name;
      a[name] = gl.getAttribLocation(p, name);
    }
    return { p, u, a };
  }

  // A line set: Float32 xyz + Float32 rgba per vertex.
  function lineSet(gl, prog, mode) {
    const vao = gl.createVertexArray(), buf = gl.createBuffer();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.enableVertexAttribArray(prog.a.p);
    gl.vertexAttribPointer(prog.a.p, 3, gl.FLOAT, false, 28, 0);
    gl.enableVertexAttribArray(prog.a.c);
    gl.vertexAttribPointer(prog.a.c, 4, gl.FLOAT, false, 28, 12);
    gl.bindVertexArray(null);
    return {
      vao, buf, count: 0, mode,
      set(data) {
        gl.bindBuffer(gl.ARRAY_BUFFER, buf);
        gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
        this.count = data.length / 7;
      },
    };
  }

  // ---------------------------------------------------------------- viewer
  function start(D) {
    const H = D.H, n = D.n, m = 3 * n, Q = H.quantiser;
    const duration = D.times[D.frames - 1] || 0;
    const canvas = $("view");
    const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2");
    const pp = program(gl, POINT_VS, POINT_FS), lp = program(gl, LINE_VS, LINE_FS);

    // Per-drone buffers, refilled from the decoded arrays each frame (no copy: views).
    const mk = () => gl.createBuffer();
    const B = { q0: mk(), q1: mk(), g0: mk(), g1: mk(), c0: mk(), c1: mk(), flag: mk() };
    const flags = new Uint8Array(n);
    const attrib = (vao, name, buf, size, type, norm) => {
      const loc = pp.a[name];
      if (loc === undefined || loc < 0) return;
      gl.bindVertexArray(vao);
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, norm, 0, 0);
    };
    // Planar positions (all x, all y, all z): three attribute streams per buffer.
    const planar = (vao, name, buf) => {
      const loc = pp.a[name];
      gl.bindVertexArray(vao);
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, 3, gl.UNSIGNED_SHORT, false, 6, 0);
    };
    const inter = new Uint16Array(m), interB = new Uint16Array(m);
    const interG = new Uint16Array(m), interGB = new Uint16Array(m);
    function interleave(src, k, out) {
      const a = k * m;
      for (let i = 0; i < n; i++) {
        out[3 * i] = src[a + i]; out[3 * i + 1] = src[a + n + i]; out[3 * i + 2] = src[a + 2 * n + i];
      }
    }
    const droneVao = gl.createVertexArray(), ghostVao = gl.createVertexArray();
    for (const b of [B.q0, B.q1, B.g0, B.g1]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, m * 2, gl.DYNAMIC_DRAW);
    }
    for (const b of [B.c0, B.c1]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, m, gl.DYNAMIC_DRAW);
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, B.flag);
    gl.bufferData(gl.ARRAY_BUFFER, n, gl.DYNAMIC_DRAW);
    planar(droneVao, "q0", B.q0); planar(droneVao, "q1", B.q1);
    attrib(droneVao, "c0", B.c0, 3, gl.UNSIGNED_BYTE, true);
    attrib(droneVao, "c1", B.c1, 3, gl.UNSIGNED_BYTE, true);
    attrib(droneVao, "flag", B.flag, 1, gl.UNSIGNED_BYTE, false);
    planar(ghostVao, "q0", B.g0); planar(ghostVao, "q1", B.g1);
    attrib(ghostVao, "c0", B.c0, 3, gl.UNSIGNED_BYTE, true);
    attrib(ghostVao, "c1", B.c1, 3, gl.UNSIGNED_BYTE, true);
    attrib(ghostVao, "flag", B.flag, 1, gl.UNSIGNED_BYTE, false);
    gl.bindVertexArray(null);

    // World extent from the quantiser.
    const lo = Q.origin, hi = [0, 1, 2].map((c) => Q.origin[c] + 65535 * Q.step[c]);
    const box = H.airspace ? [H.airspace.min, H.airspace.max] : null;
    const ext = [0, 1, 2].map((c) => hi[c] - lo[c]);
    const size = Math.max(ext[0], ext[1], ext[2], 10);
    // Sprite radius: a fifth of the minimum distance (a show) or R_s / 2 (a run), m.
    const spacing = H.limits.min_distance_m || 1.5;
    const radius = Math.max(0.25, Math.min(1.2, spacing * (H.kind === "run" ? 0.5 : 0.2)));

    // Static lines: ground grid, airspace box, obstacles, leader path, homes.
    const sets = {
      grid: lineSet(gl, lp, gl.LINES), box: lineSet(gl, lp, gl.LINES),
      obst: lineSet(gl, lp, gl.LINES), obstFill: lineSet(gl, lp, gl.TRIANGLES),
      leader: lineSet(gl, lp, gl.LINE_STRIP), homes: lineSet(gl, lp, gl.LINES),
      pairs: lineSet(gl, lp, gl.LINES), drift: lineSet(gl, lp, gl.LINES),
      sel: lineSet(gl, lp, gl.LINES), fs: lineSet(gl, lp, gl.LINES),
    };
    {
      const v = [];
      const push = (a, b, c) => v.push(a[0], a[1], a[2], c[0], c[1], c[2], c[3], b[0], b[1], b[2], c[0], c[1], c[2], c[3]);
      const gx0 = Math.min(lo[0], box ? box[0][0] : lo[0]), gx1 = Math.max(hi[0], box ? box[1][0] : hi[0]);
      const gy0 = Math.min(lo[1], box ? box[0][1] : lo[1]), gy1 = Math.max(hi[1], box ? box[1][1] : hi[1]);
      const stepG = Math.pow(10, Math.floor(Math.log10(Math.max(gx1 - gx0, gy1 - gy0) / 4))) || 1;
      const x0 = Math.floor(gx0 / stepG) * stepG, x1 = Math.ceil(gx1 / stepG) * stepG;
      const y0 = Math.floor(gy0 / stepG) * stepG, y1 = Math.ceil(gy1 / stepG) * stepG;
      const gc = [0.25, 0.3, 0.38, 0.6], ac = [0.45, 0.52, 0.62, 0.9];
      for (let x = x0; x <= x1 + 1e-9; x += stepG) push([x, y0, 0], [x, y1, 0], Math.abs(x) < 1e-9 ? ac : gc);
      for (let y = y0; y <= y1 + 1e-9; y += stepG) push([x0, y, 0], [x1, y, 0], Math.abs(y) < 1e-9 ? ac : gc);
      // North (x) and west (y) axes from the origin.
      push([0, 0, 0.02], [stepG, 0, 0.02], [1, 0.35, 0.35, 1]);
      push([0, 0, 0.02], [0, stepG, 0.02], [0.35, 1, 0.45, 1]);
      sets.grid.set(new Float32Array(v));
      v.length = 0;
      if (box) {
        const [a, b] = box, c = [0.4, 0.7, 1.0, 0.55];
        const P = (i) => [i & 1 ? b[0] : a[0], i & 2 ? b[1] : a[1], i & 4 ? b[2] : a[2]];
        for (let i = 0; i < 8; i++) for (const bit of [1, 2, 4]) if (!(i & bit)) push(P(i), P(i | bit), c);
      }
      sets.box.set(new Float32Array(v));
      v.length = 0;
      const f = [];
      for (const o of H.obstacles) {
        const seg = 28, c = [1.0, 0.62, 0.3, 0.9];
        for (let s = 0; s < seg; s++) {
          const a0 = (2 * Math.PI * s) / seg, a1 = (2 * Math.PI * (s + 1)) / seg;
          const p = (a, z) => [o.center[0] + o.radius * Math.cos(a), o.center[1] + o.radius * Math.sin(a), z];
          push(p(a0, o.z_min), p(a1, o.z_min), c);
          push(p(a0, o.z_max), p(a1, o.z_max), c);
          if (s % 4 === 0) push(p(a0, o.z_min), p(a0, o.z_max), c);
          const shade = 0.35 + 0.25 * Math.cos(a0 - 0.8), fc = [shade, shade * 0.7, shade * 0.45, 0.55];
          for (const q of [p(a0, o.z_min), p(a1, o.z_min), p(a1, o.z_max), p(a0, o.z_min), p(a1, o.z_max), p(a0, o.z_max)]) f.push(...q, ...fc);
        }
      }
      sets.obst.set(new Float32Array(v));
      sets.obstFill.set(new Float32Array(f));
      v.length = 0;
      for (const p of H.leader) v.push(p[0], p[1], p[2], 1.0, 0.85, 0.3, 1.0);
      sets.leader.set(new Float32Array(v));
      v.length = 0;
      const hs = radius * 0.9, hc = [0.55, 0.6, 0.7, 0.8];
      for (const h of H.homes) {
        push([h[0] - hs, h[1], 0.01], [h[0] + hs, h[1], 0.01], hc);
        push([h[0], h[1] - hs, 0.01], [h[0], h[1] + hs, 0.01], hc);
      }
      sets.homes.set(new Float32Array(v));
    }

    // ---------------------------------------------------------- state
    const S = {
      t: 0, playing: false, speed: 1, ghosts: !!D.ghost, drift: !!D.ghost, byCheck: true,
      pairs: true, leader: true, box: true, obst: true, homes: true, charts: true,
      yaw: 1.9, pitch: 0.32, dist: size * 1.1,
      target: [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, Math.max(0, (lo[2] + hi[2]) / 2)],
      selected: -1, mvp: null, w: 1, h: 1,
    };
    const home = { yaw: S.yaw, pitch: S.pitch, dist: S.dist, target: S.target.slice() };

    function frameAt(t) {
      let a = 0, b = D.frames - 1;
      if (t >= D.times[b]) return b;
      while (b - a > 1) {
        const c = (a + b) >> 1;
        if (D.times[c] <= t) a = c; else b = c;
      }
      return a;
    }
    const lostAt = H.lost_s.map((x) => (x === null ? Infinity : x));

    // Failsafe actions per drone at a frame, replayed from the header's changes
    // ([frame, drone, action], frame order); entries outside the scene are ignored.
    const fsChanges = (Array.isArray(H.failsafe) ? H.failsafe : []).filter((c) =>
      Array.isArray(c) && c.length === 3 && c[0] >= 0 && c[0] < D.frames && c[1] >= 0 && c[1] < n);
    const fsNames = Array.isArray(H.failsafe_actions) ? H.failsafe_actions : [];
    const fsName = (a) => fsNames[a] || `action ${a}`;
    const fsNow = new Uint8Array(n);
    let fsFrame = -1, fsNext = 0;
    function failsafeAt(k) {
      if (k < fsFrame) { fsNow.fill(0); fsNext = 0; }
      while (fsNext < fsChanges.length && fsChanges[fsNext][0] <= k) {
        const c = fsChanges[fsNext++];
        fsNow[c[1]] = c[2];
      }
      fsFrame = k;
      return fsNow;
    }

    function camera() {
      const dpr = window.devicePixelRatio || 1;
      const w = Math.max(1, Math.round(canvas.clientWidth * dpr)), h = Math.max(1, Math.round(canvas.clientHeight * dpr));
      if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
      S.w = w; S.h = h;
      const cp = Math.cos(S.pitch);
      const eye = [S.target[0] + S.dist * cp * Math.cos(S.yaw), S.target[1] + S.dist * cp * Math.sin(S.yaw), S.target[2] + S.dist * Math.sin(S.pitch)];
      const fov = (45 * Math.PI) / 180;
      const proj = perspective(fov, w / h, S.dist * 0.01, S.dist * 20 + size * 4);
      S.mvp = mul(proj, lookAt(eye, S.target, [0, 0, 1]));
      S.pxPerUnit = h / 2 / Math.tan(fov / 2);
    }

    function drawLines(set, blend) {
      if (!set.count) return;
      gl.useProgram(lp.p);
      gl.uniformMatrix4fv(lp.u.mvp, false, S.mvp);
      if (blend) gl.enable(gl.BLEND); else gl.disable(gl.BLEND);
      gl.bindVertexArray(set.vao);
      gl.drawArrays(set.mode, 0, set.count);
    }

    // Dequantised position of drone i at frame k (from planar arrays), m.
    const at = (P, k, i) => [0, 1, 2].map((c) => Q.origin[c] + P[k * m + c * n + i] * Q.step[c]);
    function lerpAt(P, k, k1, a, i) {
      const p = at(P, k, i), q = at(P, k1, i);
      return [p[0] + (q[0] - p[0]) * a, p[1] + (q[1] - p[1]) * a, p[2] + (q[2] - p[2]) * a];
    }

    let lastFrame = -1, lastDrawMs = 0;
    function render() {
      const t0 = performance.now();
      camera();
      const k = frameAt(S.t), k1 = Math.min(k + 1, D.frames - 1);
      const span = D.times[k1] - D.times[k];
      const alpha = span > 0 ? Math.min(1, Math.max(0, (S.t - D.times[k]) / span)) : 0;
      if (k !== lastFrame) {
        interleave(D.pos, k, inter); interleave(D.pos, k1, interB);
        gl.bindBuffer(gl.ARRAY_BUFFER, B.q0); gl.bufferSubData(gl.ARRAY_BUFFER, 0, inter);
        gl.bindBuffer(gl.ARRAY_BUFFER, B.q1); gl.bufferSubData(gl.ARRAY_BUFFER, 0, interB);
        gl.bindBuffer(gl.ARRAY_BUFFER, B.c0); gl.bufferSubData(gl.ARRAY_BUFFER, 0, D.col.subarray(k * m, k * m + m));
        gl.bindBuffer(gl.ARRAY_BUFFER, B.c1); gl.bufferSubData(gl.ARRAY_BUFFER, 0, D.col.subarray(k1 * m, k1 * m + m));
        flags.fill(0);
        for (let j = D.flagIndex[k]; j < D.flagIndex[k + 1]; j++) flags[D.flagDrone[j]] = D.flagBits[j];
        gl.bindBuffer(gl.ARRAY_BUFFER, B.flag); gl.bufferSubData(gl.ARRAY_BUFFER, 0, flags);
        if (D.ghost) {
          interleave(D.ghost, k, interG); interleave(D.ghost, k1, interGB);
          gl.bindBuffer(gl.ARRAY_BUFFER, B.g0); gl.bufferSubData(gl.ARRAY_BUFFER, 0, interG);
          gl.bindBuffer(gl.ARRAY_BUFFER, B.g1); gl.bufferSubData(gl.ARRAY_BUFFER, 0, interGB);
        }
        failsafeAt(k);
        lastFrame = k;
        frameChanged(k);
      }
      // Dynamic lines: close pairs of this frame, drift of every live drone.
      {
        const v = [];
        if (S.pairs) {
          for (let j = D.pairIndex[k]; j < D.pairIndex[k + 1]; j++) {
            const a = lerpAt(D.pos, k, k1, alpha, D.pairIJ[2 * j]), b = lerpAt(D.pos, k, k1, alpha, D.pairIJ[2 * j + 1]);
            v.push(...a, 1, 0.2, 0.2, 1, ...b, 1, 0.2, 0.2, 1);
          }
        }
        sets.pairs.set(new Float32Array(v));
        if (D.ghost && S.drift) {
          const dv = new Float32Array(n * 14);
          let c = 0;
          for (let i = 0; i < n; i++) {
            if (S.t >= lostAt[i]) continue;
            const a = lerpAt(D.pos, k, k1, alpha, i), b = lerpAt(D.ghost, k, k1, alpha, i);
            dv.set([a[0], a[1], a[2], 1, 0.85, 0.2, 0.9, b[0], b[1], b[2], 1, 0.85, 0.2, 0.9], c);
            c += 14;
          }
          sets.drift.set(dv.subarray(0, c));
        } else sets.drift.count = 0;
        const sv = [];
        if (S.selected >= 0) {
          const p = lerpAt(D.pos, k, k1, alpha, S.selected), r = radius * 2.2, c = [1, 1, 1, 1];
          for (let s = 0; s < 24; s++) {
            const a0 = (2 * Math.PI * s) / 24, a1 = (2 * Math.PI * (s + 1)) / 24;
            sv.push(p[0] + r * Math.cos(a0), p[1] + r * Math.sin(a0), p[2], ...c, p[0] + r * Math.cos(a1), p[1] + r * Math.sin(a1), p[2], ...c);
          }
          sv.push(p[0], p[1], 0, 0.6, 0.6, 0.6, 0.8, p[0], p[1], p[2], 0.6, 0.6, 0.6, 0.8);
        }
        sets.sel.set(new Float32Array(sv));
        // A ring facing the camera around each drone a failsafe holds, lands, returns or
        // has landed: two circles, so the ring is visible on every screen.
        const fv = [];
        if (fsChanges.length) {
          const cy = Math.cos(S.yaw), sy = Math.sin(S.yaw), cp = Math.cos(S.pitch), sp = Math.sin(S.pitch);
          const right = [-sy, cy, 0], up = [-sp * cy, -sp * sy, cp], c = [...FAILSAFE_RGB, 1];
          for (let i = 0; i < n; i++) {
            if (!FAILSAFE_MARKED.has(fsNow[i])) continue;
            const p = lerpAt(D.pos, k, k1, alpha, i);
            for (const r of [radius * 1.6, radius * 1.75]) {
              for (let s = 0; s < 20; s++) {
                const a0 = (2 * Math.PI * s) / 20, a1 = (2 * Math.PI * (s + 1)) / 20;
                const q = (a) => [0, 1, 2].map((j) => p[j] + r * (Math.cos(a) * right[j] + Math.sin(a) * up[j]));
                fv.push(...q(a0), ...c, ...q(a1), ...c);
              }
            }
          }
        }
        sets.fs.set(new Float32Array(fv));
      }
      gl.viewport(0, 0, S.w, S.h);
      gl.clearColor(0.043, 0.059, 0.09, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
      drawLines(sets.grid, true);
      if (S.homes) drawLines(sets.homes, true);
      if (S.leader) drawLines(sets.leader, false);
      // Drones first (opaque), then everything translucent over them.
      gl.disable(gl.BLEND);
      gl.useProgram(pp.p);
      gl.uniformMatrix4fv(pp.u.mvp, false, S.mvp);
      gl.uniform3fv(pp.u.origin, Q.origin);
      gl.uniform3fv(pp.u.stp, Q.step);
      gl.uniform1f(pp.u.alpha, alpha);
      gl.uniform1f(pp.u.radius, radius * 2);
      gl.uniform1f(pp.u.pxPerUnit, S.pxPerUnit);
      gl.uniform1i(pp.u.byCheck, S.byCheck ? 1 : 0);
      gl.uniform3fv(pp.u.checkCol, CHECKS.flatMap((c) => c[1]));
      gl.uniform1i(pp.u.mode, 0);
      gl.bindVertexArray(droneVao);
      gl.drawArrays(gl.POINTS, 0, n);
      drawLines(sets.pairs, false);
      drawLines(sets.sel, true);
      drawLines(sets.fs, false);
      if (D.ghost && S.ghosts) {
        gl.enable(gl.BLEND);
        gl.depthMask(false);
        gl.useProgram(pp.p);
        gl.uniform1i(pp.u.mode, 1);
        gl.bindVertexArray(ghostVao);
        gl.drawArrays(gl.POINTS, 0, n);
        gl.depthMask(true);
      }
      drawLines(sets.drift, true);
      if (S.obst) {
        gl.depthMask(false);
        drawLines(sets.obstFill, true);
        gl.depthMask(true);
        drawLines(sets.obst, true);
      }
      if (S.box) drawLines(sets.box, true);
      gl.bindVertexArray(null);
      drawCursor();
      $("clock").textContent = `${S.t.toFixed(2)} / ${duration.toFixed(1)} s`;
      $("clock-big").textContent = `${S.t.toFixed(2)} s`;
      if (document.activeElement !== $("slider")) $("slider").value = S.t;
      lastDrawMs = performance.now() - t0;
    }

    // ---------------------------------------------------------- HUD, lists
    const legend = [];
    legend.push(...CHECKS.map((c) => `<div><span style="background:rgb(${c[1].map((x) => Math.round(x * 255)).join(",")})"></span>${c[2]}</div>`));
    if (D.ghost) legend.push(`<div><span style="background:none;border:2px solid #d8e6ff"></span>${H.kind === "run" ? "slot" : "designed"}</div>`);
    if (fsChanges.length) legend.push(`<div><span style="background:none;border:2px solid rgb(${FAILSAFE_RGB.map((x) => Math.round(x * 255)).join(",")})"></span>failsafe (hold, land, return, landed)</div>`);
    $("legend").innerHTML = legend.join("");
    const kindWord = { designed: "designed show", flown: "flown show", run: "run" }[H.kind];
    $("title").textContent = `${H.name} — ${kindWord}, ${n} drones, ${D.frames} frames at ${H.fps} fps`;
    document.title = `${H.name} — swarmshow view`;

    function entryAt(t) {
      for (const e of H.timeline) if (t >= e.t_start_s && t < e.t_end_s) return `${e.name}: ${t < e.t_arrive_s ? "moving" : "holding"}`;
      return "";
    }
    const vlist = $("vlist"), elist = $("elist");
    const fmt = (x, d = 3) => (x === null || x === undefined || Number.isNaN(x) ? "-" : Number(x).toFixed(d));
    $("vtitle").textContent = `Violations (${H.violations.length})`;
    H.violations.forEach((v, idx) => {
      const li = document.createElement("li");
      li.textContent = `${v.t_first_s.toFixed(2)} s  ${v.check}  ${v.drones.join(" / ")}  ${fmt(v.worst)} vs ${fmt(v.limit)}  (${v.frames})`;
      li.title = `first ${v.t_first_s.toFixed(2)} s, last ${v.t_last_s.toFixed(2)} s, worst at ${v.t_worst_s.toFixed(2)} s`;
      li.onclick = () => jumpViolation(idx);
      vlist.appendChild(li);
    });
    if (!H.violations.length) vlist.innerHTML = "<li>none</li>";
    $("etitle").textContent = `Events (${H.events.length})`;
    H.events.forEach((e) => {
      const li = document.createElement("li");
      li.textContent = `${e.t.toFixed(2)} s  ${e.kind}${e.drone === null ? "" : "  drone " + e.drone}  ${e.detail}`;
      li.style.color = EVENT_COLOURS[e.kind] || "";
      li.onclick = () => { seek(e.t); if (e.drone !== null && e.drone < n) select(e.drone); };
      elist.appendChild(li);
    });
    if (!H.events.length) elist.innerHTML = "<li>none</li>";
    const nameIndex = new Map(H.names.map((s, i) => [s, i]));
    let currentViolation = -1;
    function jumpViolation(idx) {
      const v = H.violations[idx];
      if (!v) return;
      currentViolation = idx;
      [...vlist.children].forEach((li, j) => li.classList.toggle("current", j === idx));
      const i = nameIndex.get(v.drones[0]);
      if (i !== undefined) select(i);
      seek(v.t_first_s);
    }

    function frameChanged(k) {
      const nf = D.flagIndex[k + 1] - D.flagIndex[k], np = D.pairIndex[k + 1] - D.pairIndex[k];
      const lost = lostAt.filter((x) => x <= S.t).length;
      const parts = [];
      if (nf) parts.push(`${nf} drone(s) breaking a check`);
      if (np) parts.push(`${np} close pair(s)`);
      if (lost) parts.push(`${lost} lost`);
      const inFs = {};
      for (let i = 0; i < n; i++) if (FAILSAFE_MARKED.has(fsNow[i])) inFs[fsName(fsNow[i])] = (inFs[fsName(fsNow[i])] || 0) + 1;
      const fsParts = Object.entries(inFs).map(([a, c]) => `${a} ${c}`);
      if (fsParts.length) parts.push(`failsafe: ${fsParts.join(", ")}`);
      $("status").textContent = parts.join(", ");
      $("formation").textContent = entryAt(S.t);
      showSelected(k);
    }
    function showSelected(k) {
      if (S.selected < 0) { $("selected").textContent = ""; return; }
      const i = S.selected, p = at(D.pos, k, i), c = D.col.subarray(k * m + 3 * i, k * m + 3 * i + 3);
      let s = `${H.names[i]}  (${p.map((x) => x.toFixed(2)).join(", ")}) m  rgb ${c.join(",")}`;
      if (D.ghost) {
        const g = at(D.ghost, k, i);
        s += `\ndrift ${Math.hypot(p[0] - g[0], p[1] - g[1], p[2] - g[2]).toFixed(3)} m`;
      }
      for (let j = D.flagIndex[k]; j < D.flagIndex[k + 1]; j++) {
        if (D.flagDrone[j] === i) s += "\nbreaks: " + CHECKS.filter((c) => D.flagBits[j] & c[0]).map((c) => c[2]).join(", ");
      }
      if (S.t >= lostAt[i]) s += `\nlost at ${lostAt[i].toFixed(2)} s`;
      if (fsNow[i] !== 0) s += `\nfailsafe: ${fsName(fsNow[i])}`;
      $("selected").textContent = s;
    }
    function select(i) {
      S.selected = i;
      lastFrame = -1;
      draw();
    }

    // ---------------------------------------------------------- charts
    const chartCanvas = $("charts");
    const C = H.charts, L = H.limits;
    const panels = [
      { title: "altitude max (m)", series: [[C.altitude_max_m, "#7fd1ff"]], limits: [[L.altitude_m, "#ff5050"], [L.nav_altitude_m, "#888", true]] },
      { title: "horizontal speed max (m/s)", series: [[C.speed_xy_max_mps, "#b18cff"]], limits: [[L.speed_xy_mps, "#ff5050"]] },
      { title: "vertical speed max ↑ / ↓ (m/s)", series: [[C.climb_max_mps, "#5fe0ff"], [C.descent_max_mps.map((x) => (x === null ? null : -x)), "#6f8dff"]], limits: [[L.climb_mps, "#ff5050"], [L.descent_mps === null ? null : -L.descent_mps, "#ff5050"]] },
      { title: H.kind === "run" ? "closest pair (m), R_s" : "closest pair (m)", series: [[C.closest_m, "#7dff9a"]], limits: [[L.min_distance_m, "#ff5050"]], low: true },
    ];
    if (D.ghost) panels.push({ title: H.kind === "run" ? "formation error max / RMS (m)" : "drift max / RMS (m)", series: [[C.drift_max_m, "#ffd27a"], [C.drift_rms_m, "#c9a35a"]], limits: [[L.drift_m, "#ff5050"]] });
    let chartBg = null, chartGeom = null;
    function layoutCharts() {
      const dpr = window.devicePixelRatio || 1;
      const w = Math.max(1, Math.round(chartCanvas.clientWidth * dpr)), h = Math.max(1, Math.round(chartCanvas.clientHeight * dpr));
      chartCanvas.width = w; chartCanvas.height = h;
      chartBg = document.createElement("canvas");
      chartBg.width = w; chartBg.height = h;
      const g = chartBg.getContext("2d");
      const ph = h / panels.length, left = 44 * dpr, right = 8 * dpr, top = 16 * dpr, bottom = 6 * dpr;
      chartGeom = { left, right, w, h, ph, top, bottom, dpr };
      g.font = `${11 * dpr}px system-ui, sans-serif`;
      panels.forEach((P, pi) => {
        const y0 = pi * ph + top, y1 = (pi + 1) * ph - bottom;
        let vmin = Infinity, vmax = -Infinity;
        for (const [s] of P.series) for (const x of s) if (x !== null) { vmin = Math.min(vmin, x); vmax = Math.max(vmax, x); }
        for (const [l] of P.limits) if (l !== null && l !== undefined) { vmin = Math.min(vmin, l); vmax = Math.max(vmax, l); }
        if (!(vmin <= vmax)) { vmin = 0; vmax = 1; }
        if (P.low || vmin > 0) vmin = Math.min(0, vmin);
        const pad = (vmax - vmin) * 0.08 || 1;
        vmax += pad;
        if (vmin < 0) vmin -= pad;
        P.y = (v) => y1 - ((v - vmin) / (vmax - vmin)) * (y1 - y0);
        P.x = (t) => left + (duration > 0 ? t / duration : 0) * (w - left - right);
        g.fillStyle = "#111826"; g.fillRect(left, y0, w - left - right, y1 - y0);
        g.fillStyle = "#9fb3d1"; g.fillText(P.title, left, y0 - 3 * dpr);
        g.fillStyle = "#6b7a92";
        g.fillText(vmax.toPrecision(3), 2 * dpr, y0 + 10 * dpr);
        g.fillText(vmin.toPrecision(3), 2 * dpr, y1);
        if (vmin < 0 && vmax > 0) { g.strokeStyle = "#2a3446"; g.beginPath(); g.moveTo(left, P.y(0)); g.lineTo(w - right, P.y(0)); g.stroke(); }
        // Formation holds as bands.
        g.fillStyle = "#ffffff0d";
        for (const e of H.timeline) g.fillRect(P.x(e.t_arrive_s), y0, P.x(e.t_end_s) - P.x(e.t_arrive_s), y1 - y0);
        for (const [s, colour] of P.series) {
          g.strokeStyle = colour; g.lineWidth = dpr; g.beginPath();
          let pen = false;
          for (let k = 0; k < s.length; k++) {
            if (s[k] === null) { pen = false; continue; }
            const X = P.x(D.times[k]), Y = P.y(s[k]);
            if (pen) g.lineTo(X, Y); else g.moveTo(X, Y);
            pen = true;
          }
          g.stroke();
        }
        for (const [l, colour, dashed] of P.limits) {
          if (l === null || l === undefined) continue;
          g.strokeStyle = colour; g.setLineDash(dashed ? [4 * dpr, 4 * dpr] : [6 * dpr, 3 * dpr]);
          g.beginPath(); g.moveTo(left, P.y(l)); g.lineTo(w - right, P.y(l)); g.stroke();
          g.setLineDash([]);
          g.fillStyle = colour; g.fillText(`limit ${l}`, left + 4 * dpr, P.y(l) + 11 * dpr);
        }
      });
    }
    function drawCursor() {
      if (!S.charts || !chartBg) return;
      const g = chartCanvas.getContext("2d"), G = chartGeom;
      g.clearRect(0, 0, G.w, G.h);
      g.drawImage(chartBg, 0, 0);
      const k = frameAt(S.t);
      g.font = `${11 * G.dpr}px ui-monospace, monospace`;
      panels.forEach((P, pi) => {
        const X = P.x(S.t);
        g.strokeStyle = "#ffffffb0"; g.lineWidth = G.dpr;
        g.beginPath(); g.moveTo(X, pi * G.ph + G.top); g.lineTo(X, (pi + 1) * G.ph - G.bottom); g.stroke();
        const vals = P.series.map(([s]) => s[k]).filter((x) => x !== null).map((x) => x.toFixed(2));
        g.fillStyle = "#ffffff"; g.textAlign = "right";
        g.fillText(vals.join(" / "), G.w - G.right, pi * G.ph + G.top - 3 * G.dpr);
        g.textAlign = "left";
      });
    }

    // Time bar marks: formations (bands and names), events, violations.
    function drawMarks() {
      const c = $("marks"), dpr = window.devicePixelRatio || 1;
      c.width = Math.round(c.clientWidth * dpr); c.height = Math.round(c.clientHeight * dpr);
      const g = c.getContext("2d"), w = c.width, pad = 8 * dpr;
      const X = (t) => pad + (duration > 0 ? t / duration : 0) * (w - 2 * pad);
      g.font = `${10 * dpr}px system-ui, sans-serif`;
      H.timeline.forEach((e, j) => {
        g.fillStyle = j % 2 ? "#1d2a40" : "#24344f";
        g.fillRect(X(e.t_start_s), 0, X(e.t_end_s) - X(e.t_start_s), 14 * dpr);
        g.fillStyle = "#3d5a86";
        g.fillRect(X(e.t_arrive_s), 10 * dpr, X(e.t_end_s) - X(e.t_arrive_s), 4 * dpr);
        g.fillStyle = "#b7c6df";
        if (X(e.t_end_s) - X(e.t_start_s) > 30 * dpr) g.fillText(e.name, X(e.t_start_s) + 2 * dpr, 9 * dpr);
      });
      for (const e of H.events) {
        g.fillStyle = EVENT_COLOURS[e.kind] || "#aaa";
        g.fillRect(X(e.t) - dpr, 14 * dpr, 2 * dpr, 8 * dpr);
      }
      g.fillStyle = "#ff4fd8";
      for (const v of H.violations) g.fillRect(X(v.t_first_s) - dpr, 16 * dpr, 2 * dpr, 6 * dpr);
    }

    // ---------------------------------------------------------- controls
    const toggles = [
      ["ghosts", "ghosts (G)", !!D.ghost], ["drift", "drift (D)", !!D.ghost], ["byCheck", "colour by check (V)", true],
      ["pairs", "close pairs (P)", true], ["leader", "leader path (L)", H.leader.length > 0],
      ["box", "airspace (B)", !!H.airspace], ["obst", "obstacles (O)", H.obstacles.length > 0],
      ["homes", "homes (H)", H.homes.length > 0], ["charts", "charts (C)", true],
    ];
    const boxes = {};
    for (const [key, label, enabled] of toggles) {
      if (!enabled) continue;
      const l = document.createElement("label"), cb = document.createElement("input");
      cb.type = "checkbox"; cb.checked = S[key];
      cb.onchange = () => setToggle(key, cb.checked);
      l.append(cb, " " + label);
      $("toggles").appendChild(l);
      boxes[key] = cb;
    }
    function setToggle(key, v) {
      if (!(key in boxes)) return;
      S[key] = v; boxes[key].checked = v;
      if (key === "charts") { $("app").classList.toggle("nocharts", !v); resize(); }
      draw();
    }
    const slider = $("slider");
    slider.max = duration; slider.step = Math.max(0.001, 1 / H.fps / 4);
    slider.oninput = () => { S.t = +slider.value; draw(); };
    $("play").onclick = () => setPlaying(!S.playing);
    $("speed").onchange = () => { S.speed = +$("speed").value; };
    $("helpbtn").onclick = () => { $("help").hidden = !$("help").hidden; };
    function setPlaying(p) {
      if (p && S.t >= duration) S.t = 0;
      S.playing = p;
      $("play").textContent = p ? "❚❚" : "▶";
      if (p) { lastTick = performance.now(); requestAnimationFrame(tick); }
    }
    function stepSpeed(dir) {
      const sel = $("speed"), j = Math.max(0, Math.min(sel.options.length - 1, sel.selectedIndex + dir));
      sel.selectedIndex = j; S.speed = +sel.value;
    }
    function seek(t) {
      S.t = Math.max(0, Math.min(duration, t));
      render();
      return frameAt(S.t);
    }
    window.addEventListener("keydown", (e) => {
      if (e.target.tagName === "SELECT" || e.ctrlKey || e.metaKey || e.altKey) return;
      const k = frameAt(S.t), big = e.shiftKey;
      const keys = {
        " ": () => setPlaying(!S.playing),
        ArrowRight: () => seek(big ? S.t + 10 : D.times[Math.min(D.frames - 1, k + 1)]),
        ArrowLeft: () => seek(big ? S.t - 10 : D.times[S.t > D.times[k] + 1e-9 ? k : Math.max(0, k - 1)]),
        Home: () => seek(0), End: () => seek(duration),
        "+": () => stepSpeed(1), "=": () => stepSpeed(1), "-": () => stepSpeed(-1),
        n: () => jumpViolation(Math.min(H.violations.length - 1, currentViolation + 1)),
        N: () => jumpViolation(Math.max(0, currentViolation - 1)),
        g: () => setToggle("ghosts", !S.ghosts), d: () => setToggle("drift", !S.drift),
        v: () => setToggle("byCheck", !S.byCheck), p: () => setToggle("pairs", !S.pairs),
        l: () => setToggle("leader", !S.leader), b: () => setToggle("box", !S.box),
        o: () => setToggle("obst", !S.obst), h: () => setToggle("homes", !S.homes),
        c: () => setToggle("charts", !S.charts),
        r: () => { Object.assign(S, { yaw: home.yaw, pitch: home.pitch, dist: home.dist, target: home.target.slice() }); draw(); },
        "?": () => { $("help").hidden = !$("help").hidden; },
        Escape: () => { $("help").hidden = true; select(-1); },
      };
      const f = keys[e.key] || keys[e.key.toLowerCase()];
      if (f && !(e.key === " " && e.target.tagName === "BUTTON")) { f(); e.preventDefault(); }
    });

    // Orbit, pan, zoom, pick.
    let drag = null;
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener("pointerdown", (e) => {
      canvas.setPointerCapture(e.pointerId);
      drag = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, pan: e.button === 2 || e.shiftKey };
      canvas.style.cursor = "grabbing";
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        const s = (S.dist * 1.2) / canvas.clientHeight, cy = Math.cos(S.yaw), sy = Math.sin(S.yaw);
        // Screen right is (−sin yaw, cos yaw) seen from the eye; screen up moves along the view.
        S.target[0] += s * (-dx * -sy + dy * -cy * Math.sin(S.pitch));
        S.target[1] += s * (-dx * cy + dy * -sy * Math.sin(S.pitch));
        S.target[2] += s * dy * Math.cos(S.pitch);
      } else {
        S.yaw -= dx * 0.006;
        S.pitch = Math.max(-0.1, Math.min(1.55, S.pitch + dy * 0.006));
      }
      draw();
    });
    canvas.addEventListener("pointerup", (e) => {
      if (drag && Math.hypot(e.clientX - drag.x0, e.clientY - drag.y0) < 4) pick(e.offsetX, e.offsetY);
      drag = null; canvas.style.cursor = "grab";
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      S.dist = Math.max(size * 0.02, Math.min(size * 20, S.dist * Math.exp(e.deltaY * 0.0015)));
      draw();
    }, { passive: false });

    // Screen position (CSS px) of drone i now.
    function project(i) {
      const k = frameAt(S.t), k1 = Math.min(k + 1, D.frames - 1);
      const span = D.times[k1] - D.times[k];
      const a = span > 0 ? Math.min(1, Math.max(0, (S.t - D.times[k]) / span)) : 0;
      const p = lerpAt(D.pos, k, k1, a, i), M = S.mvp;
      const x = M[0] * p[0] + M[4] * p[1] + M[8] * p[2] + M[12];
      const y = M[1] * p[0] + M[5] * p[1] + M[9] * p[2] + M[13];
      const w = M[3] * p[0] + M[7] * p[1] + M[11] * p[2] + M[15];
      const W = canvas.clientWidth, Hh = canvas.clientHeight;
      const r = canvas.getBoundingClientRect();
      return { x: r.left + ((x / w + 1) / 2) * W, y: r.top + ((1 - y / w) / 2) * Hh, depth: w, visible: w > 0, radiusPx: Math.max(2, (radius * 2 * S.pxPerUnit) / w / 2 / (window.devicePixelRatio || 1)) };
    }
    function pick(x, y) {
      const r = canvas.getBoundingClientRect();
      let best = -1, bd = 14;
      for (let i = 0; i < n; i++) {
        const p = project(i);
        const d = Math.hypot(p.x - r.left - x, p.y - r.top - y);
        if (p.visible && d < bd) { bd = d; best = i; }
      }
      select(best);
    }

    let pending = false, lastTick = 0, fpsCount = null;
    function draw() {
      if (pending || S.playing) return;
      pending = true;
      requestAnimationFrame(() => { pending = false; render(); });
    }
    function tick(now) {
      if (!S.playing) return;
      const dt = Math.min(0.25, (now - lastTick) / 1000);
      lastTick = now;
      S.t += dt * S.speed;
      if (S.t >= duration) { S.t = duration; setPlaying(false); }
      render();
      if (fpsCount) fpsCount.push(now);
      if (S.playing) requestAnimationFrame(tick);
    }
    function resize() { layoutCharts(); drawMarks(); render(); }
    window.addEventListener("resize", resize);
    // Deep links: #t=175&yaw=1.9&pitch=0.3&dist=120 (seconds, radians, metres).
    for (const [key, value] of new URLSearchParams(location.hash.slice(1))) {
      const v = parseFloat(value);
      if (!Number.isFinite(v)) continue;
      if (key === "t") S.t = Math.max(0, Math.min(duration, v));
      if (key === "yaw" || key === "pitch" || key === "dist") S[key] = v;
    }
    resize();

    // ---------------------------------------------------------- test and tool API
    Object.assign(SV, {
      info: () => ({
        name: H.name, kind: H.kind, drones: n, frames: D.frames, fps: H.fps, duration,
        quantiser: Q, violations: H.violations.length, events: H.events.length,
        flags: D.flagDrone.length, pairs: D.pairIJ.length / 2, ghosts: !!D.ghost,
        failsafe: fsChanges.length,
      }),
      // The failsafe action's name of drone i at frame k ("none" without one).
      failsafe: (i, k) => {
        let a = 0;
        for (const c of fsChanges) { if (c[0] > k) break; if (c[1] === i) a = c[2]; }
        return fsName(a);
      },
      // Drones the page marks as in failsafe now, and the text of the selection.
      failsafeMarked: () => [...fsNow].flatMap((a, i) => (FAILSAFE_MARKED.has(a) ? [i] : [])),
      selectedText: () => $("selected").textContent,
      statusText: () => $("status").textContent,
      seek, project, select, setToggle,
      frameAt, frameTime: (k) => D.times[k],
      sample: (i, k) => ({
        p: at(D.pos, k, i), ghost: D.ghost ? at(D.ghost, k, i) : null,
        rgb: Array.from(D.col.subarray(k * m + 3 * i, k * m + 3 * i + 3)),
      }),
      camera: (c) => { Object.assign(S, c); render(); },
      lastDrawMs: () => lastDrawMs,
      // Play from `from` for `seconds` of wall time at `speed`; resolves with the
      // measured requestAnimationFrame rate (each callback renders one frame).
      measureFps: (seconds, speed, from) => new Promise((resolve) => {
        S.t = from || 0; S.speed = speed || 1; fpsCount = [];
        const t0 = performance.now();
        setPlaying(true);
        setTimeout(() => {
          const stamps = fpsCount, t1 = performance.now();
          fpsCount = null; setPlaying(false);
          const gaps = stamps.slice(1).map((x, j) => x - stamps[j]).sort((a, b) => a - b);
          resolve({
            frames: stamps.length, seconds: (t1 - t0) / 1000, fps: stamps.length / ((t1 - t0) / 1000),
            median_frame_ms: gaps.length ? gaps[gaps.length >> 1] : null,
            worst_frame_ms: gaps.length ? gaps[gaps.length - 1] : null, last_draw_ms: lastDrawMs,
          });
        }, seconds * 1000);
      }),
    });
  }

  async function main() {
    try {
      const text = $("swarm-data").textContent.trim();
      const t0 = performance.now();
      const D = parse(await inflate(fromBase64(text)));
      SV.decodeMs = performance.now() - t0;
      start(D);
      SV.ready = true;
    } catch (e) {
      SV.error = String((e && e.stack) || e);
      const box = $("error");
      box.hidden = false;
      box.textContent = "swarmshow view cannot show this file:\n" + ((e && e.message) || e);
      console.error(e);
    }
  }
  main();
})();
