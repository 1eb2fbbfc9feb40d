"use strict";
// The facelsys viewer: a small WebGL 2 renderer for labelled polygon meshes.
//
// The mesh arrives as one binary blob (see facelsys/viewer/payload.py), embedded as base64 in
// a static page or fetched from `facelsys watch`. Triangles are drawn unindexed, so each one
// can be flat-shaded in its face's label colour (normals come from screen-space derivatives)
// and identified by gl_VertexID / 3 when picking. Polygon edges are drawn in the fragment
// shader from barycentric coordinates, only on the triangle edges that are polygon edges.
(() => {
  const config = JSON.parse(document.getElementById("facelsys-config").textContent);
  const live = config.mode === "live";
  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
  const viewer = { ready: false, version: null, error: null, config };
  window.facelsysViewer = viewer; // for tests and the curious

  if (!gl) {
    $("nogl").style.display = "block";
    return;
  }

  // ---- the binary mesh payload ---------------------------------------------------------
  const DTYPES = { float32: Float32Array, uint32: Uint32Array, uint8: Uint8Array };
  const EDGE_LIMIT = 200000; // above this many faces edges only darken the picture (render.py)

  function parsePayload(buffer) {
    const magic = new TextDecoder().decode(new Uint8Array(buffer, 0, 4));
    if (magic !== "FLSV") throw new Error("not a facelsys mesh payload");
    const headerLength = new DataView(buffer).getUint32(4, true);
    const meta = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 8, headerLength)));
    const arrays = {};
    for (const a of meta.arrays) {
      arrays[a.name] = new DTYPES[a.dtype](buffer, 8 + headerLength + a.offset, a.count);
    }
    return { meta, arrays };
  }

  function decodeBase64(text) {
    const clean = text.replace(/\s+/g, "");
    const bytes = new Uint8Array(Math.floor((clean.length * 3) / 4) - (clean.endsWith("==") ? 2 : clean.endsWith("=") ? 1 : 0));
    const chunk = 1 << 22; // a multiple of 4 characters: atob on 4 MB at a time
    let at = 0;
    for (let start = 0; start < clean.length; start += chunk) {
      const binary = atob(clean.slice(start, start + chunk));
      for (let i = 0; i < binary.length; i++) bytes[at + i] = binary.charCodeAt(i);
      at += binary.length;
    }
    return bytes.buffer;
  }

  // ---- shaders ---------------------------------------------------------------------------
  const SURFACE_VS = `#version 300 es
    in vec3 a_position;
    in uint a_label;
    in uint a_edges;
    uniform mat4 u_view, u_projection;
    uniform sampler2D u_palette;
    out vec3 v_viewPosition;
    out vec3 v_bary;
    flat out vec3 v_color;
    flat out uint v_edges;
    void main() {
      vec4 p = u_view * vec4(a_position, 1.0);
      v_viewPosition = p.xyz;
      int corner = gl_VertexID % 3;
      v_bary = vec3(corner == 0, corner == 1, corner == 2);
      v_color = texelFetch(u_palette, ivec2(int(a_label), 0), 0).rgb;
      v_edges = a_edges;
      gl_Position = u_projection * p;
    }`;
  const SURFACE_FS = `#version 300 es
    precision highp float;
    in vec3 v_viewPosition;
    in vec3 v_bary;
    flat in vec3 v_color;
    flat in uint v_edges;
    uniform bool u_lighting, u_showEdges;
    out vec4 o_color;
    void main() {
      vec3 color = v_color;
      if (u_lighting) {
        vec3 n = normalize(cross(dFdx(v_viewPosition), dFdy(v_viewPosition)));
        vec3 key = normalize(vec3(0.35, 0.55, 1.0));
        vec3 fill = normalize(vec3(-0.6, -0.2, 0.5));
        float light = 0.32 + 0.6 * max(dot(n, key), 0.0) + 0.18 * max(dot(n, fill), 0.0);
        color = min(color * light, vec3(1.0));
      }
      if (u_showEdges) {
        // distance to edge (k, k+1) is the barycentric coordinate of the opposite corner
        vec3 coverage = smoothstep(vec3(0.0), fwidth(v_bary) * 1.1, v_bary);
        float inside = 1.0;
        if ((v_edges & 1u) != 0u) inside = min(inside, coverage.z);
        if ((v_edges & 2u) != 0u) inside = min(inside, coverage.x);
        if ((v_edges & 4u) != 0u) inside = min(inside, coverage.y);
        color = mix(vec3(0.19), color, inside);
      }
      o_color = vec4(color, 1.0);
    }`;
  const PICK_VS = `#version 300 es
    in vec3 a_position;
    uniform mat4 u_view, u_projection;
    flat out uint v_triangle;
    void main() {
      v_triangle = uint(gl_VertexID / 3) + 1u;
      gl_Position = u_projection * u_view * vec4(a_position, 1.0);
    }`;
  const PICK_FS = `#version 300 es
    precision highp float;
    flat in uint v_triangle;
    out vec4 o_color;
    void main() {
      uvec4 bytes = (uvec4(v_triangle) >> uvec4(0u, 8u, 16u, 24u)) & 255u;
      o_color = vec4(bytes) / 255.0;
    }`;

  function program(vsSource, fsSource) {
    const compile = (type, source) => {
      const shader = gl.createShader(type);
      gl.shaderSource(shader, source);
      gl.compileShader(shader);
      if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
      return shader;
    };
    const p = gl.createProgram();
    gl.attachShader(p, compile(gl.VERTEX_SHADER, vsSource));
    gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fsSource));
    gl.bindAttribLocation(p, 0, "a_position");
    gl.bindAttribLocation(p, 1, "a_label");
    gl.bindAttribLocation(p, 2, "a_edges");
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const uniforms = {};
    const count = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < count; i++) {
      const name = gl.getActiveUniform(p, i).name;
      uniforms[name] = gl.getUniformLocation(p, name);
    }
    return { program: p, uniforms };
  }
  const surface = program(SURFACE_VS, SURFACE_FS);
  const picking = program(PICK_VS, PICK_FS);

  // ---- the mesh on the GPU ---------------------------------------------------------------
  let mesh = null; // {meta, arrays, triangles, labels (per vertex), buffers, bySeed}

  function groupBySeed(triSeed, seeds) {
    // CSR of triangles per seed face (a counting sort), so painting a seed face recolours
    // its descendants at once
    const offsets = new Uint32Array(seeds + 1);
    for (let t = 0; t < triSeed.length; t++) offsets[triSeed[t] + 1]++;
    for (let s = 0; s < seeds; s++) offsets[s + 1] += offsets[s];
    const fill = offsets.slice(0, seeds);
    const triangles = new Uint32Array(triSeed.length);
    for (let t = 0; t < triSeed.length; t++) triangles[fill[triSeed[t]]++] = t;
    return { offsets, triangles };
  }

  function setMesh(payload) {
    const { meta, arrays } = payload;
    const count = meta.triangles;
    const positions = new Float32Array(count * 9);
    const labels = new Uint16Array(count * 3);
    const edges = new Uint8Array(count * 3);
    const { positions: vertex, triangles, tri_face: triFace, face_label: faceLabel } = arrays;
    const triEdges = arrays.tri_edges;
    for (let t = 0; t < count; t++) {
      const label = faceLabel[triFace[t]];
      const mask = triEdges[t];
      for (let k = 0; k < 3; k++) {
        const v = 3 * triangles[3 * t + k];
        const o = 9 * t + 3 * k;
        positions[o] = vertex[v];
        positions[o + 1] = vertex[v + 1];
        positions[o + 2] = vertex[v + 2];
        labels[3 * t + k] = label;
        edges[3 * t + k] = mask;
      }
    }
    if (mesh) for (const b of mesh.buffers) gl.deleteBuffer(b);
    const vao = mesh ? mesh.vao : gl.createVertexArray();
    gl.bindVertexArray(vao);
    const buffer = (data, location, size, type, integer) => {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(location);
      if (integer) gl.vertexAttribIPointer(location, size, type, 0, 0);
      else gl.vertexAttribPointer(location, size, type, false, 0, 0);
      return b;
    };
    const buffers = [
      buffer(positions, 0, 3, gl.FLOAT, false),
      buffer(labels, 1, 1, gl.UNSIGNED_SHORT, true),
      buffer(edges, 2, 1, gl.UNSIGNED_BYTE, true),
    ];
    gl.bindVertexArray(null);
    let bySeed = null;
    if (arrays.face_seed) {
      const triSeed = new Uint32Array(count);
      for (let t = 0; t < count; t++) triSeed[t] = arrays.face_seed[triFace[t]];
      bySeed = groupBySeed(triSeed, meta.seed_faces || 0);
    }
    const first = !mesh;
    if (first && config.edges === "auto") $("edges").checked = meta.faces <= EDGE_LIMIT;
    mesh = { meta, arrays, labels, buffers, vao, bySeed, count };
    setPalette(meta.labels);
    if (first || meta.extent > 2 * camera.extent || meta.extent < camera.extent / 2) frame(meta.extent);
    showLegend();
    $("status").textContent = statusText();
    requestDraw();
  }

  const palette = gl.createTexture();
  function setPalette(labels) {
    const rgba = new Uint8Array(Math.max(labels.length, 1) * 4);
    labels.forEach((label, i) => {
      const hex = parseInt(label.color.slice(1), 16);
      rgba.set([(hex >> 16) & 255, (hex >> 8) & 255, hex & 255, 255], 4 * i);
    });
    gl.bindTexture(gl.TEXTURE_2D, palette);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, rgba.length / 4, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  }

  // ---- camera: orbit about a target, Z up --------------------------------------------------
  const camera = { yaw: -0.95, pitch: 0.48, distance: 3, target: [0, 0, 0], extent: 1, fov: 0.6 };

  function frame(extent) {
    camera.extent = extent;
    camera.distance = (extent / 2 / Math.sin(camera.fov / 2)) * 1.05;
    camera.target = [0, 0, 0];
  }

  function eye() {
    const c = Math.cos(camera.pitch);
    const t = camera.target;
    return [
      t[0] + camera.distance * c * Math.cos(camera.yaw),
      t[1] + camera.distance * c * Math.sin(camera.yaw),
      t[2] + camera.distance * Math.sin(camera.pitch),
    ];
  }

  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const unit = (a) => {
    const l = Math.hypot(a[0], a[1], a[2]) || 1;
    return [a[0] / l, a[1] / l, a[2] / l];
  };

  function cameraAxes() {
    const forward = unit(sub(camera.target, eye()));
    const right = unit(cross(forward, [0, 0, 1]));
    return { forward, right, up: cross(right, forward) };
  }

  function viewMatrix() {
    const e = eye();
    const { forward: f, right: r, up: u } = cameraAxes();
    // column-major lookAt
    return new Float32Array([
      r[0], u[0], -f[0], 0,
      r[1], u[1], -f[1], 0,
      r[2], u[2], -f[2], 0,
      -dot(r, e), -dot(u, e), dot(f, e), 1,
    ]);
  }

  function projectionMatrix() {
    const aspect = canvas.width / Math.max(canvas.height, 1);
    const near = Math.max(camera.distance - camera.extent, camera.distance * 0.01);
    const far = camera.distance + camera.extent * 2;
    const f = 1 / Math.tan(camera.fov / 2);
    return new Float32Array([
      f / aspect, 0, 0, 0,
      0, f, 0, 0,
      0, 0, (far + near) / (near - far), -1,
      0, 0, (2 * far * near) / (near - far), 0,
    ]);
  }

  // ---- drawing ---------------------------------------------------------------------------
  let drawQueued = false;
  function requestDraw() {
    if (drawQueued) return;
    drawQueued = true;
    requestAnimationFrame(draw);
  }

  function resize() {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.round(canvas.clientWidth * ratio);
    const height = Math.round(canvas.clientHeight * ratio);
    if (canvas.width !== width || canvas.height !== height) {
      canvas.width = width;
      canvas.height = height;
    }
  }

  function drawWith(shader, setUniforms) {
    gl.useProgram(shader.program);
    gl.uniformMatrix4fv(shader.uniforms.u_view, false, viewMatrix());
    gl.uniformMatrix4fv(shader.uniforms.u_projection, false, projectionMatrix());
    setUniforms(shader.uniforms);
    gl.bindVertexArray(mesh.vao);
    gl.drawArrays(gl.TRIANGLES, 0, mesh.count * 3);
    gl.bindVertexArray(null);
  }

  function draw() {
    drawQueued = false;
    resize();
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    if (!mesh) return;
    if (mesh.labelsDirty) {
      gl.bindBuffer(gl.ARRAY_BUFFER, mesh.buffers[1]);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, mesh.labels);
      mesh.labelsDirty = false;
    }
    gl.enable(gl.DEPTH_TEST);
    gl.enable(gl.CULL_FACE);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, palette);
    drawWith(surface, (u) => {
      gl.uniform1i(u.u_palette, 0);
      gl.uniform1i(u.u_lighting, $("lighting").checked ? 1 : 0);
      gl.uniform1i(u.u_showEdges, $("edges").checked ? 1 : 0);
    });
    viewer.ready = true;
    viewer.drawn = (viewer.drawn || 0) + 1;
  }

  // ---- picking: the triangle under a pixel, from an id-coloured render -----------------
  const pickTarget = { framebuffer: null, width: 0, height: 0 };

  function pickTriangle(clientX, clientY) {
    if (!mesh) return -1;
    const rect = canvas.getBoundingClientRect();
    const x = Math.floor(((clientX - rect.left) * canvas.width) / rect.width);
    const y = Math.floor(((rect.bottom - clientY) * canvas.height) / rect.height);
    if (x < 0 || y < 0 || x >= canvas.width || y >= canvas.height) return -1;
    if (pickTarget.width !== canvas.width || pickTarget.height !== canvas.height) {
      if (pickTarget.framebuffer) gl.deleteFramebuffer(pickTarget.framebuffer);
      const color = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, color);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, canvas.width, canvas.height);
      const depth = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
      gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, canvas.width, canvas.height);
      pickTarget.framebuffer = gl.createFramebuffer();
      gl.bindFramebuffer(gl.FRAMEBUFFER, pickTarget.framebuffer);
      gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, color, 0);
      gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
      Object.assign(pickTarget, { width: canvas.width, height: canvas.height });
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, pickTarget.framebuffer);
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(x, y, 1, 1);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.enable(gl.CULL_FACE);
    drawWith(picking, () => {});
    const pixel = new Uint8Array(4);
    gl.readPixels(x, y, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
    gl.disable(gl.SCISSOR_TEST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const id = (pixel[0] | (pixel[1] << 8) | (pixel[2] << 16) | (pixel[3] << 24)) >>> 0;
    return id - 1;
  }

  /** The face under a pixel: {face, seed} (seed null when the mesh carries no provenance). */
  viewer.pick = (clientX, clientY) => {
    const t = pickTriangle(clientX, clientY);
    if (t < 0) return null;
    const face = mesh.arrays.tri_face[t];
    return { face, seed: mesh.arrays.face_seed ? mesh.arrays.face_seed[face] : null };
  };

  // ---- the legend, and choosing a label to paint with ----------------------------------------
  const paint = { choice: null, stroke: new Map() };
  viewer.paint = paint;
  let paintLabels = []; // [{name, text}] from the watch server, when the program can be painted

  function statusText() {
    const m = mesh.meta;
    const parts = [`${m.faces.toLocaleString("en")} faces`, `${m.vertices.toLocaleString("en")} vertices`];
    if (m.summary) parts.unshift(m.summary);
    return parts.join(" · ");
  }

  function showLegend() {
    const list = $("legend");
    list.textContent = "";
    const canPaint = live && mesh && mesh.bySeed && paintLabels.length;
    const rows = mesh.meta.labels.map((label, id) => ({ ...label, id }));
    if (canPaint) rows.push({ name: "erase", color: "#ffffff", faces: null, id: -1, erase: true });
    for (const row of rows) {
      const item = document.createElement("li");
      const paintable = canPaint && (row.erase || paintLabels.some((p) => p.name === row.name));
      if (paintable) item.classList.add("paintable");
      if (row.faces === 0) item.classList.add("empty");
      if (paint.choice && paint.choice.name === row.name) item.classList.add("chosen");
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = row.color;
      const name = document.createElement("span");
      name.textContent = row.erase ? "erase (back to the file's paint)" : row.name;
      const count = document.createElement("span");
      count.className = "count";
      count.textContent = row.faces === null ? "" : row.faces.toLocaleString("en");
      item.append(swatch, name, count);
      item.dataset.label = row.name;
      if (paintable) {
        item.addEventListener("click", () => {
          paint.choice = paint.choice && paint.choice.name === row.name ? null : row;
          showLegend();
        });
      }
      list.append(item);
    }
    $("hint").textContent = paint.choice
      ? `painting ${paint.choice.erase ? "erase" : paint.choice.name}: click or drag over faces ` +
        "(their seed faces are painted); shift-drag turns the view, right-drag pans"
      : canPaint
        ? "pick a label to paint seed faces with it"
        : "";
  }

  function paintSeed(seed) {
    if (seed === null || paint.stroke.has(seed)) return;
    paint.stroke.set(seed, paint.choice.name);
    if (paint.choice.erase) return; // the file's own paint shows again after the re-run
    const { offsets, triangles } = mesh.bySeed;
    for (let i = offsets[seed]; i < offsets[seed + 1]; i++) {
      const t = triangles[i];
      mesh.labels.fill(paint.choice.id, 3 * t, 3 * t + 3);
    }
    mesh.labelsDirty = true;
    requestDraw();
  }

  // A change goes to the watch server as JSON with the page's token: the server takes no
  // POST without both, so no other page (a form, a no-cors fetch) can paint into the file.
  async function post(route, data) {
    try {
      const reply = await fetch(route, {
        method: "POST",
        headers: { "Content-Type": "application/json", [config.token_header]: config.token },
        body: JSON.stringify(data),
      });
      return await reply.json();
    } catch (error) {
      return { ok: false, error: `the watch server does not answer (${error.message})` };
    }
  }

  async function sendStroke() {
    if (!paint.stroke.size) return;
    const faces = [...paint.stroke.keys()];
    const label = paint.choice.erase ? null : paintLabels.find((p) => p.name === paint.choice.name).text;
    paint.stroke = new Map();
    const answer = await post("/paint", { label, faces });
    if (!answer.ok) $("hint").textContent = `not painted: ${answer.error}`;
    poll();
  }

  // ---- mouse: orbit, zoom, pan, paint ------------------------------------------------------
  let drag = null;
  let pendingPaint = null;
  canvas.addEventListener("contextmenu", (event) => event.preventDefault());
  canvas.addEventListener("pointerdown", (event) => {
    canvas.setPointerCapture(event.pointerId);
    const painting = paint.choice && event.button === 0 && !event.shiftKey && mesh && mesh.bySeed;
    const mode = painting ? "paint" : event.button === 0 && !event.ctrlKey ? "orbit" : "pan";
    drag = { mode, x: event.clientX, y: event.clientY };
    if (painting) queuePaint(event);
  });
  canvas.addEventListener("pointermove", (event) => {
    if (!drag) return;
    const dx = event.clientX - drag.x;
    const dy = event.clientY - drag.y;
    drag.x = event.clientX;
    drag.y = event.clientY;
    if (drag.mode === "paint") {
      queuePaint(event);
    } else if (drag.mode === "orbit") {
      camera.yaw -= dx * 0.008;
      camera.pitch = Math.max(-1.55, Math.min(1.55, camera.pitch + dy * 0.008));
      requestDraw();
    } else {
      const { right, up } = cameraAxes();
      const scale = (2 * camera.distance * Math.tan(camera.fov / 2)) / canvas.clientHeight;
      for (let k = 0; k < 3; k++) camera.target[k] += (-dx * right[k] + dy * up[k]) * scale;
      requestDraw();
    }
  });
  canvas.addEventListener("pointerup", () => {
    if (drag && drag.mode === "paint") {
      flushPaint();
      sendStroke();
    }
    drag = null;
  });
  canvas.addEventListener(
    "wheel",
    (event) => {
      event.preventDefault();
      camera.distance *= Math.exp(event.deltaY * 0.001);
      requestDraw();
    },
    { passive: false },
  );

  function queuePaint(event) {
    // one pick per animation frame, however fast the pointer moves
    const first = pendingPaint === null;
    pendingPaint = { x: event.clientX, y: event.clientY };
    if (first) requestAnimationFrame(flushPaint);
  }

  function flushPaint() {
    if (!pendingPaint) return;
    const hit = viewer.pick(pendingPaint.x, pendingPaint.y);
    pendingPaint = null;
    if (hit) paintSeed(hit.seed);
  }

  $("edges").checked = config.edges === true; // "auto": decided by the first mesh's size
  for (const id of ["edges", "lighting"]) $(id).addEventListener("change", requestDraw);
  window.addEventListener("resize", requestDraw);
  $("title").textContent = config.title;

  function showError(text) {
    $("error").textContent = text || "";
    viewer.error = text || null;
  }

  // ---- static page: the embedded mesh ---------------------------------------------------
  if (!live) {
    setMesh(parsePayload(decodeBase64($("facelsys-mesh").textContent)));
    return;
  }

  // ---- live page: poll the watch server --------------------------------------------------
  let shown = { version: null, which: null };
  let paramsKey = null;
  let polling = null;

  async function poll() {
    clearTimeout(polling);
    try {
      const state = await (await fetch("/state", { cache: "no-store" })).json();
      showError(state.error);
      paintLabels = state.paint_labels || [];
      $("seed-toggle").hidden = !state.version;
      showParams(state.params || []);
      const which = $("show-seed").checked ? "seed" : "result";
      if (state.version && (state.version !== shown.version || which !== shown.which)) {
        const reply = await fetch(`/mesh/${which}?v=${state.version}`, { cache: "no-store" });
        if (reply.ok) {
          setMesh(parsePayload(await reply.arrayBuffer()));
          shown = { version: state.version, which };
          Object.assign(viewer, shown);
        }
      }
      if (state.building) $("status").textContent = "running…";
      else if (mesh) $("status").textContent = statusText();
    } catch (error) {
      $("status").textContent = `the watch server does not answer (${error.message})`;
    }
    polling = setTimeout(poll, 400);
  }
  $("show-seed").addEventListener("change", poll);

  function showParams(params) {
    const key = JSON.stringify(params.map((p) => [p.name, p.low, p.high]));
    const panel = $("params");
    if (key === paramsKey) {
      for (const p of params) {
        const input = panel.querySelector(`input[data-name="${p.name}"]`);
        if (input && document.activeElement !== input) {
          input.value = p.value;
          input.parentElement.querySelector(".value").textContent = format(p.value);
        }
      }
      return;
    }
    paramsKey = key;
    panel.textContent = "";
    if (!params.length) return;
    const heading = document.createElement("h1");
    heading.textContent = "params";
    panel.append(heading);
    for (const p of params) {
      const row = document.createElement("div");
      row.className = "param";
      const label = document.createElement("label");
      label.textContent = p.name;
      const value = document.createElement("span");
      value.className = "value";
      value.textContent = format(p.value);
      const input = document.createElement("input");
      input.dataset.name = p.name;
      if (p.low !== null && p.high !== null) {
        Object.assign(input, { type: "range", min: p.low, max: p.high, step: (p.high - p.low) / 200 });
      } else {
        Object.assign(input, { type: "number", step: "any" });
      }
      input.value = p.value;
      input.addEventListener("input", () => (value.textContent = format(Number(input.value))));
      input.addEventListener("change", async () => {
        const answer = await post("/params", { [p.name]: Number(input.value) });
        if (!answer.ok) $("hint").textContent = `not set: ${answer.error}`;
        poll();
      });
      row.append(label, value, input);
      panel.append(row);
    }
  }

  const format = (x) => (Math.abs(x) >= 1000 || x === Math.round(x) ? String(x) : x.toPrecision(3));

  poll();
})();
