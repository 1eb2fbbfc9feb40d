"use strict";
// The facelsys viewer: a small WebGL 2 renderer for labelled polygon meshes.
//
// The mesh arrives as one binary blob (see facelsys/viewer/payload.py), embedded as base64 in
// a static page or fetched from `facelsys watch`. Triangles are drawn unindexed, so each one
// can be flat-shaded in its face's label colour (normals come from screen-space derivatives)
// and identified by gl_VertexID / 3 when picking. Polygon edges are drawn in the fragment
// shader from barycentric coordinates, only on the triangle edges that are polygon edges.
//
// Live (`facelsys watch`), the page listens to the server's event stream (/events: the state,
// pushed at every change; polling /state only while the stream cannot be had), fetches the
// mesh of the generation the slider shows, and lets the user select faces of it and paint
// them into the rule file, with undo and redo.
(() => {
  const config = JSON.parse(document.getElementById("facelsys-config").textContent);
  const live = config.mode === "live";
  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
  const now = () => performance.timeOrigin + performance.now(); // epoch ms, as a benchmark saves
  // version: meshes set into the GL buffers; drawn: frames drawn; times: when each last changed
  const viewer = { ready: false, version: 0, drawn: 0, times: { version: null, drawn: null } };
  Object.assign(viewer, { error: null, config, shown: null, transport: null });
  window.facelsysViewer = viewer; // for tests, benchmarks and the curious
  if (live) document.body.classList.add("live");

  if (!gl) {
    $("nogl").style.display = "block";
    return;
  }

  // ---- the binary mesh payload ---------------------------------------------------------
  const DTYPES = { float32: Float32Array, uint32: Uint32Array, uint8: Uint8Array, int32: Int32Array };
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
    // native where the browser has it (Chromium 140+: 67 MB of a 1M-face page in ~0.1 s)
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text.trim()).buffer;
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
  // a_flags: bit 0 selected (tinted), bit 1 a printability finding (striped). A label whose
  // palette entry has alpha 0 is hidden: its triangles collapse outside the clip volume.
  // a_color: the face's own colour, for labels with a palette or ramp (u_faceColors).
  const SURFACE_VS = `#version 300 es
    in vec3 a_position;
    in uint a_label;
    in uint a_edges;
    in uint a_flags;
    in vec3 a_color;
    uniform mat4 u_view, u_projection;
    uniform sampler2D u_palette;
    uniform bool u_faceColors;
    out vec3 v_viewPosition;
    out vec3 v_bary;
    flat out vec3 v_color;
    flat out uint v_edges;
    flat out uint v_flags;
    void main() {
      vec4 p = u_view * vec4(a_position, 1.0);
      v_viewPosition = p.xyz;
      int corner = gl_VertexID % 3;
      v_bary = vec3(corner == 0, corner == 1, corner == 2);
      vec4 entry = texelFetch(u_palette, ivec2(int(a_label), 0), 0);
      v_color = u_faceColors ? a_color : entry.rgb;
      v_edges = a_edges;
      v_flags = a_flags;
      gl_Position = entry.a < 0.5 ? vec4(2.0, 2.0, 2.0, 1.0) : u_projection * p;
    }`;
  const SURFACE_FS = `#version 300 es
    precision highp float;
    in vec3 v_viewPosition;
    in vec3 v_bary;
    flat in vec3 v_color;
    flat in uint v_edges;
    flat in uint v_flags;
    uniform bool u_lighting, u_showEdges;
    out vec4 o_color;
    void main() {
      vec3 color = v_color;
      if ((v_flags & 2u) != 0u && mod(gl_FragCoord.x + gl_FragCoord.y, 10.0) < 5.0) {
        color = vec3(0.86, 0.08, 0.55);
      }
      if ((v_flags & 1u) != 0u) color = mix(color, vec3(1.0, 0.84, 0.0), 0.65);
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
    in uint a_label;
    uniform mat4 u_view, u_projection;
    uniform sampler2D u_palette;
    flat out uint v_triangle;
    void main() {
      v_triangle = uint(gl_VertexID / 3) + 1u;
      bool hidden = texelFetch(u_palette, ivec2(int(a_label), 0), 0).a < 0.5;
      gl_Position = hidden ? vec4(2.0, 2.0, 2.0, 1.0) : u_projection * u_view * vec4(a_position, 1.0);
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
    ["a_position", "a_label", "a_edges", "a_flags", "a_color"].forEach((name, i) => gl.bindAttribLocation(p, i, name));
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
  // {meta, arrays, count (triangles), flags (per vertex), buffers, vao, and, made when first
  //  needed: faceTriangles (CSR), neighbours (CSR), provenance}
  let mesh = null;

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
    const flags = new Uint8Array(count * 3);
    if (mesh) for (const b of mesh.buffers) gl.deleteBuffer(b);
    const vao = mesh ? mesh.vao : gl.createVertexArray();
    gl.bindVertexArray(vao);
    const buffer = (data, location, size, type, integer, usage = gl.STATIC_DRAW) => {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, usage);
      gl.enableVertexAttribArray(location);
      if (integer) gl.vertexAttribIPointer(location, size, type, 0, 0);
      else gl.vertexAttribPointer(location, size, type, false, 0, 0);
      return b;
    };
    const buffers = [
      buffer(positions, 0, 3, gl.FLOAT, false),
      buffer(labels, 1, 1, gl.UNSIGNED_SHORT, true),
      buffer(edges, 2, 1, gl.UNSIGNED_BYTE, true),
      buffer(flags, 3, 1, gl.UNSIGNED_BYTE, true, gl.DYNAMIC_DRAW),
    ];
    const faceColor = arrays.face_color; // r g b per face, for palette labels
    if (faceColor) {
      const colors = new Uint8Array(count * 9);
      for (let t = 0; t < count; t++) {
        const c = 3 * triFace[t];
        for (let k = 0; k < 9; k += 3) colors.set(faceColor.subarray(c, c + 3), 9 * t + k);
      }
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, colors, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(4);
      gl.vertexAttribPointer(4, 3, gl.UNSIGNED_BYTE, true, 0, 0);
      buffers.push(b);
    } else {
      gl.disableVertexAttribArray(4);
    }
    gl.bindVertexArray(null);
    const first = !mesh;
    if (first && config.edges === "auto") $("edges").checked = meta.faces <= EDGE_LIMIT;
    mesh = { meta, arrays, flags, buffers, vao, count, selected: new Uint8Array(meta.faces) };
    mesh.faceColors = Boolean(faceColor);
    mesh.selectedCount = 0;
    setPalette();
    if (first || meta.extent > 2 * camera.extent || meta.extent < camera.extent / 2) frame(meta.extent);
    viewer.version += 1;
    viewer.times.version = now();
    viewer.shown = live ? { version: meta.version, generation: meta.generation } : null;
    showLegend();
    $("status").textContent = statusText();
    if (live) meshChanged();
    requestDraw();
  }

  /** Triangles of each face (CSR by a counting sort), made once per mesh when needed. */
  function faceTriangles() {
    if (mesh.faceTriangles) return mesh.faceTriangles;
    const triFace = mesh.arrays.tri_face;
    const offsets = new Uint32Array(mesh.meta.faces + 1);
    for (let t = 0; t < triFace.length; t++) offsets[triFace[t] + 1]++;
    for (let f = 0; f < mesh.meta.faces; f++) offsets[f + 1] += offsets[f];
    const fill = offsets.slice(0, mesh.meta.faces);
    const triangles = new Uint32Array(triFace.length);
    for (let t = 0; t < triFace.length; t++) triangles[fill[triFace[t]]++] = t;
    mesh.faceTriangles = { offsets, triangles };
    return mesh.faceTriangles;
  }

  /** Set or clear flag `bit` on `faces` (an iterable of face indices). */
  function flagFaces(faces, bit, on) {
    const { offsets, triangles } = faceTriangles();
    for (const f of faces) {
      if (f < 0 || f >= mesh.meta.faces) continue;
      for (let i = offsets[f]; i < offsets[f + 1]; i++) {
        const o = 3 * triangles[i];
        for (let k = 0; k < 3; k++) mesh.flags[o + k] = on ? mesh.flags[o + k] | bit : mesh.flags[o + k] & ~bit;
      }
    }
    mesh.flagsDirty = true;
    requestDraw();
  }

  function clearFlag(bit) {
    for (let i = 0; i < mesh.flags.length; i++) mesh.flags[i] &= ~bit;
    mesh.flagsDirty = true;
    requestDraw();
  }

  /** The centre of a face and the unit normal of its first triangle. */
  function faceCentre(face) {
    const { offsets, triangles } = faceTriangles();
    const { positions, triangles: corners } = mesh.arrays;
    const centre = [0, 0, 0];
    let n = 0;
    let normal = [0, 0, 1];
    for (let i = offsets[face]; i < offsets[face + 1]; i++) {
      const t = triangles[i];
      const p = [0, 1, 2].map((k) => Array.from(positions.subarray(3 * corners[3 * t + k], 3 * corners[3 * t + k] + 3)));
      for (const q of p) for (let k = 0; k < 3; k++) centre[k] += q[k];
      n += 3;
      if (i === offsets[face]) normal = unit(cross(sub(p[1], p[0]), sub(p[2], p[0])));
    }
    return { centre: centre.map((c) => c / Math.max(n, 1)), normal };
  }

  // ---- the legend: label colours, hidden or isolated ---------------------------------------
  const hidden = new Set(); // names of hidden labels (kept across meshes)
  const palette = gl.createTexture();
  function setPalette() {
    const labels = mesh.meta.labels;
    const rgba = new Uint8Array(Math.max(labels.length, 1) * 4);
    labels.forEach((label, i) => {
      const hex = parseInt(label.color.slice(1), 16);
      rgba.set([(hex >> 16) & 255, (hex >> 8) & 255, hex & 255, hidden.has(label.name) ? 0 : 255], 4 * i);
    });
    gl.bindTexture(gl.TEXTURE_2D, palette);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, rgba.length / 4, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  }

  function setHidden(names) {
    hidden.clear();
    for (const name of names) hidden.add(name);
    setPalette();
    showLegend();
    requestDraw();
  }

  function statusText() {
    const m = mesh.meta;
    const parts = [`${m.faces.toLocaleString("en")} faces`, `${m.vertices.toLocaleString("en")} vertices`];
    if (m.summary) parts.unshift(m.summary);
    return parts.join(" · ");
  }

  function button(text, title, action) {
    const b = document.createElement("button");
    b.textContent = text;
    if (title) b.title = title;
    b.addEventListener("click", (event) => {
      event.stopPropagation();
      action();
    });
    return b;
  }

  function showLegend() {
    const list = $("legend");
    list.textContent = "";
    const names = mesh.meta.labels.map((label) => label.name);
    for (const row of mesh.meta.labels) {
      const item = document.createElement("li");
      if (row.faces === 0) item.classList.add("empty");
      if (hidden.has(row.name)) item.classList.add("hidden");
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = row.color;
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = row.name;
      const count = document.createElement("span");
      count.className = "count";
      count.textContent = row.faces.toLocaleString("en");
      const isolated = !hidden.has(row.name) && names.every((n) => n === row.name || hidden.has(n));
      const hide = button(hidden.has(row.name) ? "show" : "hide", "hide or show this label's faces", () => {
        const next = new Set(hidden);
        if (next.has(row.name)) next.delete(row.name);
        else next.add(row.name);
        setHidden(next);
      });
      hide.className = "hide";
      const only = button(isolated ? "all" : "only", "show only this label (again: all labels)", () =>
        setHidden(isolated ? [] : names.filter((n) => n !== row.name)),
      );
      only.className = "only";
      item.append(swatch, name, count, hide, only);
      if (live) {
        const pick = button("select", "select every face of this label", () => selectWhere((f) => mesh.arrays.face_label[f] === names.indexOf(row.name)));
        pick.className = "select";
        item.append(pick);
      }
      item.dataset.label = row.name;
      list.append(item);
      if (row.shades) list.append(shadeRow(row, names.indexOf(row.name)));
    }
  }

  // A palette's or ramp's shades under its label: one chip per colour its faces take, with
  // the range of k it covers and its faces; in the live page a chip selects those faces.
  function shadeRow(row, label) {
    const item = document.createElement("li");
    item.className = "shades";
    const number = (x) => (Number.isInteger(x) ? String(x) : x.toPrecision(3));
    for (const shade of row.shades) {
      const [low, high] = shade.k;
      const chip = document.createElement(live ? "button" : "span");
      chip.className = "shade";
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = shade.color;
      const range = low === high ? number(low) : `${number(low)}..${number(high)}`;
      chip.append(swatch, document.createTextNode(range));
      chip.title =
        `${row.name}(k), k ${range}: ${shade.faces.toLocaleString("en")} faces, ${shade.color}` +
        (row.ramp ? ` (ramp step ${shade.shade})` : ` (palette colour ${shade.shade}: floor(k) mod ${row.size} = ${shade.shade})`);
      if (live) {
        const rgb = parseInt(shade.color.slice(1), 16);
        const [r, g, b] = [(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255];
        chip.addEventListener("click", (event) => {
          event.stopPropagation();
          const c = mesh.arrays.face_color;
          selectWhere((f) => mesh.arrays.face_label[f] === label && c[3 * f] === r && c[3 * f + 1] === g && c[3 * f + 2] === b);
        });
      }
      item.append(chip);
    }
    return item;
  }

  // ---- camera: orbit about a target, Z up, zoom within limits ------------------------------
  const HOME = { yaw: -0.95, pitch: 0.48 };
  const camera = { ...HOME, distance: 3, target: [0, 0, 0], extent: 1, fov: 0.6 };
  viewer.camera = camera;
  const ZOOM_IN = 0.02; // the closest the eye comes: this times the mesh's extent
  const ZOOM_OUT = 12; // the farthest: this many times the distance that frames it

  function framingDistance(extent) {
    return (extent / 2 / Math.sin(camera.fov / 2)) * 1.05;
  }

  function frame(extent) {
    camera.extent = extent;
    camera.distance = framingDistance(extent);
    camera.target = [0, 0, 0];
  }

  function zoomTo(distance) {
    const low = camera.extent * ZOOM_IN;
    const high = framingDistance(camera.extent) * ZOOM_OUT;
    camera.distance = Math.min(high, Math.max(low, distance));
  }

  function fitView() {
    Object.assign(camera, HOME);
    if (mesh) frame(mesh.meta.extent);
    requestDraw();
  }
  viewer.fit = fitView;

  /** Turn the view to look at `face` from outside, close enough to see it well. */
  function flyTo(face) {
    if (!mesh || face < 0 || face >= mesh.meta.faces) return;
    const { centre, normal } = faceCentre(face);
    camera.target = centre;
    camera.yaw = Math.atan2(normal[1], normal[0]);
    camera.pitch = Math.max(-1.5, Math.min(1.5, Math.asin(Math.max(-1, Math.min(1, normal[2])))));
    const { offsets, triangles } = faceTriangles();
    const { positions, triangles: corners } = mesh.arrays;
    let size = 0;
    for (let i = offsets[face]; i < offsets[face + 1]; i++) {
      for (let k = 0; k < 3; k++) {
        const v = 3 * corners[3 * triangles[i] + k];
        size = Math.max(size, Math.hypot(positions[v] - centre[0], positions[v + 1] - centre[1], positions[v + 2] - centre[2]));
      }
    }
    zoomTo(Math.max(size * 8, camera.extent * 0.08));
    viewer.flownTo = face;
    requestDraw();
  }
  viewer.flyTo = flyTo;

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
    const reach = camera.extent + Math.hypot(...camera.target);
    const near = Math.max(camera.distance - reach, camera.distance * 0.01);
    const far = camera.distance + reach * 2;
    const f = 1 / Math.tan(camera.fov / 2);
    return new Float32Array([
      f / aspect, 0, 0, 0,
      0, f, 0, 0,
      0, 0, (far + near) / (near - far), -1,
      0, 0, (2 * far * near) / (near - far), 0,
    ]);
  }

  /** Where a point of the mesh appears on the page (client pixels), for tests and picking. */
  viewer.screenOf = (face) => {
    const p = faceCentre(face).centre;
    const v = viewMatrix();
    const m = projectionMatrix();
    const apply = (a, q) => [0, 1, 2, 3].map((r) => a[r] * q[0] + a[4 + r] * q[1] + a[8 + r] * q[2] + a[12 + r] * q[3]);
    const clip = apply(m, apply(v, [...p, 1]));
    const rect = canvas.getBoundingClientRect();
    return [rect.left + ((clip[0] / clip[3] + 1) / 2) * rect.width, rect.top + ((1 - clip[1] / clip[3]) / 2) * rect.height];
  };

  // ---- drawing ---------------------------------------------------------------------------
  let drawQueued = false;
  viewer.pendingDraw = () => drawQueued; // a frame asked for and not yet drawn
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
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, palette);
    gl.uniform1i(shader.uniforms.u_palette, 0);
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
    if (mesh.flagsDirty) {
      gl.bindBuffer(gl.ARRAY_BUFFER, mesh.buffers[3]);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, mesh.flags);
      mesh.flagsDirty = false;
    }
    gl.enable(gl.DEPTH_TEST);
    gl.enable(gl.CULL_FACE);
    drawWith(surface, (u) => {
      gl.uniform1i(u.u_lighting, $("lighting").checked ? 1 : 0);
      gl.uniform1i(u.u_faceColors, mesh.faceColors ? 1 : 0);
      gl.uniform1i(u.u_showEdges, $("edges").checked ? 1 : 0);
    });
    viewer.ready = true;
    viewer.drawn += 1;
    viewer.times.drawn = now();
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

  /** The shown mesh's payload header (faces, vertices, labels, version, generation). */
  viewer.meta = () => mesh && mesh.meta;

  /** The label name a face of the shown mesh has. */
  viewer.labelOf = (face) => mesh.meta.labels[mesh.arrays.face_label[face]].name;

  /** The face under a pixel: {face, seed} (seed null when the mesh carries no provenance). */
  viewer.pick = (clientX, clientY) => {
    const t = pickTriangle(clientX, clientY);
    if (t < 0) return null;
    const face = mesh.arrays.tri_face[t];
    return { face, seed: mesh.arrays.face_seed ? mesh.arrays.face_seed[face] : null };
  };

  // ---- mouse and keys: orbit, zoom, pan, select ----------------------------------------------
  let drag = null;
  let pendingPick = null;
  const selecting = () => live && $("select-mode").checked && mesh;
  canvas.addEventListener("contextmenu", (event) => event.preventDefault());
  canvas.addEventListener("pointerdown", (event) => {
    canvas.setPointerCapture(event.pointerId);
    const select = selecting() && event.button === 0 && !event.shiftKey;
    const mode = select ? "select" : event.button === 0 && !event.ctrlKey ? "orbit" : "pan";
    drag = { mode, x: event.clientX, y: event.clientY, remove: event.altKey };
    if (select) queuePick(event);
  });
  canvas.addEventListener("pointermove", (event) => {
    if (!drag) return;
    const dx = event.clientX - drag.x;
    const dy = event.clientY - drag.y;
    drag.x = event.clientX;
    drag.y = event.clientY;
    if (drag.mode === "select") {
      queuePick(event);
    } else if (drag.mode === "orbit") {
      camera.yaw -= dx * 0.008;
      camera.pitch = Math.max(-1.55, Math.min(1.55, camera.pitch + dy * 0.008));
      requestDraw();
    } else {
      const { right, up } = cameraAxes();
      const scale = (2 * camera.distance * Math.tan(camera.fov / 2)) / canvas.clientHeight;
      const most = camera.extent * 2; // panning stays near the mesh
      for (let k = 0; k < 3; k++) {
        camera.target[k] = Math.max(-most, Math.min(most, camera.target[k] + (-dx * right[k] + dy * up[k]) * scale));
      }
      requestDraw();
    }
  });
  canvas.addEventListener("pointerup", () => {
    if (drag && drag.mode === "select") flushPick();
    drag = null;
  });
  canvas.addEventListener(
    "wheel",
    (event) => {
      event.preventDefault();
      zoomTo(camera.distance * Math.exp(event.deltaY * 0.001));
      requestDraw();
    },
    { passive: false },
  );

  function queuePick(event) {
    // one pick per animation frame, however fast the pointer moves
    const first = pendingPick === null;
    pendingPick = { x: event.clientX, y: event.clientY, remove: drag && drag.remove };
    if (first) requestAnimationFrame(flushPick);
  }

  function flushPick() {
    if (!pendingPick) return;
    const hit = viewer.pick(pendingPick.x, pendingPick.y);
    const remove = pendingPick.remove;
    pendingPick = null;
    if (hit) setSelected([hit.face], !remove);
  }

  $("edges").checked = config.edges === true; // "auto": decided by the first mesh's size
  for (const id of ["edges", "lighting"]) $(id).addEventListener("change", requestDraw);
  $("fit").addEventListener("click", fitView);
  window.addEventListener("resize", requestDraw);
  $("title").textContent = config.title;

  function typing(event) {
    const t = event.target;
    return t && (t.tagName === "TEXTAREA" || (t.tagName === "INPUT" && t.type !== "checkbox" && t.type !== "range"));
  }

  document.addEventListener("keydown", (event) => {
    if (typing(event)) return;
    const key = event.key.toLowerCase();
    if ((event.ctrlKey || event.metaKey) && live) {
      if (key === "z" && !event.shiftKey) undoRedo("undo");
      else if ((key === "z" && event.shiftKey) || key === "y") undoRedo("redo");
      else return;
      event.preventDefault();
    } else if (key === "f" && !event.altKey) {
      fitView();
    }
  });

  function showError(text) {
    $("error").textContent = text || "";
    viewer.error = text || null;
  }

  // ---- static page: the embedded mesh, or (config.meshes_from_parent: the notebook's
  // widget) each mesh its parent frame posts, set in place so the camera stays --------------
  if (!live) {
    const embedded = $("facelsys-mesh").textContent.trim();
    if (embedded) setMesh(parsePayload(decodeBase64(embedded)));
    if (config.meshes_from_parent) {
      window.addEventListener("message", (event) => {
        const data = event.data;
        if (event.source !== window.parent || !data || data.type !== "facelsys-mesh") return;
        try {
          setMesh(parsePayload(data.buffer));
          window.parent.postMessage({ type: "facelsys-shown", id: data.id }, "*");
        } catch (error) {
          showError(`this mesh could not be shown: ${error.message}`);
        }
      });
      window.parent.postMessage({ type: "facelsys-ready" }, "*");
    }
    return;
  }

  // ---- live page: the state, pushed by the server ---------------------------------------
  let state = null;
  const hint = (text) => ($("hint").textContent = text || "");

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

  // The event stream, with polling only while it cannot be had (EventSource itself
  // reconnects after a dropped connection; a refusal, e.g. 503, closes it for good).
  let polling = null;
  function listen() {
    const source = new EventSource("/events");
    source.addEventListener("state", (event) => onState(JSON.parse(event.data)));
    source.addEventListener("open", () => {
      viewer.transport = "events";
      clearInterval(polling);
      polling = null;
    });
    source.addEventListener("error", () => {
      if (source.readyState !== EventSource.CLOSED) return; // reconnecting by itself
      viewer.transport = "polling";
      if (polling === null) polling = setInterval(poll, 400);
      setTimeout(listen, 5000);
    });
  }

  async function poll() {
    try {
      onState(await (await fetch("/state", { cache: "no-store" })).json());
    } catch (error) {
      $("status").textContent = `the watch server does not answer (${error.message})`;
    }
  }

  function onState(next) {
    state = next;
    if (scrub.position !== "end" && scrub.position > state.generations) scrub.position = state.generations;
    showError(state.error);
    showParams(state.params || []);
    $("notes").textContent = (state.notes || []).join("\n");
    showWarnings(state.warnings || []);
    showReport(state.report);
    showScrub();
    showPaint();
    if (state.building) $("status").textContent = "running…";
    else if (mesh) $("status").textContent = statusText();
    wantMesh();
  }

  // ---- the generation slider: any generation of the last good run, from the kept results ----
  // position: "end" (the result, following re-runs) or a generation number (kept across
  // re-runs, clamped when the run gets fewer generations)
  const scrub = { position: "end", notKept: null };
  viewer.scrub = scrub;

  function scrubEnd() {
    return state.generations + (state.final ? 1 : 0);
  }

  function wantedGeneration() {
    if (scrub.position === "end") return state.final ? "final" : state.generations;
    return Math.min(scrub.position, state.generations);
  }

  function showScrub() {
    const input = $("generation");
    input.max = String(scrubEnd());
    const wanted = wantedGeneration();
    if (document.activeElement !== input || scrub.position === "end") {
      input.value = String(wanted === "final" ? scrubEnd() : wanted);
    }
    $("generation-name").textContent =
      wanted === "final" ? `final (after ${state.generations} and the finally steps)` : `${wanted} of ${state.generations}`;
    const kept = state.kept || {};
    $("kept").textContent =
      kept.budget === undefined
        ? ""
        : `kept results: ${sizeText(kept.bytes)} of ${sizeText(kept.budget)} (generations ${ranges(kept.generations || [])})`;
    $("generation-note").textContent = scrub.notKept || "";
  }

  const sizeText = (bytes) =>
    bytes >= 1 << 30 ? `${(bytes / 2 ** 30).toFixed(1)} GiB` : bytes >= 1 << 20 ? `${(bytes / 2 ** 20).toFixed(1)} MB` : `${Math.ceil(bytes / 1024)} kB`;

  function ranges(numbers) {
    const out = [];
    for (const n of numbers) {
      const last = out[out.length - 1];
      if (last && last[1] === n - 1) last[1] = n;
      else out.push([n, n]);
    }
    return out.map(([a, b]) => (a === b ? `${a}` : `${a}–${b}`)).join(", ") || "none";
  }

  $("generation").addEventListener("input", () => {
    const value = Number($("generation").value);
    scrub.position = value >= scrubEnd() ? "end" : value;
    showScrub();
    wantMesh();
  });

  // ---- fetching meshes: the newest wanted one, one fetch at a time, a few kept in the page ----
  const cache = new Map(); // "version:generation" -> ArrayBuffer, for scrubbing back and forth
  const CACHE_BYTES = 256 << 20;
  let loading = false;

  function wantedKey() {
    return state && state.version ? `${state.version}:${wantedGeneration()}` : null;
  }

  async function wantMesh() {
    if (loading) return; // the fetch under way looks again when it ends
    const key = wantedKey();
    if (!key || key === scrub.failed || (viewer.shown && `${viewer.shown.version}:${viewer.shown.generation}` === key)) return;
    loading = true;
    try {
      const generation = wantedGeneration();
      let buffer = cache.get(key);
      if (!buffer) {
        const end = generation === (state.final ? "final" : state.generations);
        const route = end ? `/mesh/result?v=${state.version}` : `/mesh/generation?g=${generation}&v=${state.version}`;
        const reply = await fetch(route, { cache: "no-store" });
        if (!reply.ok) {
          const answer = await reply.json().catch(() => ({ error: `HTTP ${reply.status}` }));
          scrub.notKept = `generation ${generation} cannot be shown: ${answer.error}`;
          scrub.failed = key;
          showScrub();
          return;
        }
        buffer = await reply.arrayBuffer();
      }
      scrub.notKept = scrub.failed = null;
      const payload = parsePayload(buffer);
      const got = `${payload.meta.version}:${payload.meta.generation}`;
      for (const old of cache.keys()) if (!old.startsWith(`${payload.meta.version}:`)) cache.delete(old);
      cache.set(got, buffer);
      let bytes = 0;
      for (const [k, b] of [...cache.entries()].reverse()) {
        bytes += b.byteLength;
        if (bytes > CACHE_BYTES) cache.delete(k);
      }
      setMesh(payload);
      showScrub();
    } catch (error) {
      $("status").textContent = `the watch server does not answer (${error.message})`;
    } finally {
      loading = false;
    }
    wantMesh();
  }

  // ---- params: sliders, what overrides the file, and a reset --------------------------------
  let paramsKey = null;
  function showParams(params) {
    const key = JSON.stringify(params.map((p) => [p.name, p.low, p.high]));
    const panel = $("params");
    if (key !== paramsKey) {
      paramsKey = key;
      panel.textContent = "";
      if (params.length) {
        const heading = document.createElement("h1");
        heading.textContent = "params";
        panel.append(heading);
      }
      for (const p of params) {
        const row = document.createElement("div");
        row.className = "param";
        row.dataset.name = p.name;
        const label = document.createElement("label");
        label.textContent = p.name;
        const value = document.createElement("span");
        value.className = "value";
        const input = document.createElement("input");
        input.dataset.name = p.name;
        if (p.low !== null && p.high !== null) {
          Object.assign(input, { type: "range", min: p.low, max: p.high, step: (p.high - p.low) / 200 });
        } else {
          Object.assign(input, { type: "number", step: "any" });
        }
        input.addEventListener("input", () => (value.textContent = format(Number(input.value))));
        input.addEventListener("change", async () => {
          const answer = await post("/params", { [p.name]: Number(input.value) });
          if (!answer.ok) hint(`not set: ${answer.error}`);
        });
        const override = document.createElement("div");
        override.className = "override";
        row.append(label, value, input, override);
        panel.append(row);
      }
    }
    for (const p of params) {
      const row = panel.querySelector(`.param[data-name="${p.name}"]`);
      const input = row.querySelector("input");
      // a focused slider keeps what the hand is doing, unless the server dropped its
      // override (a reset, or the file's newer value): then the slider shows the value used
      const dropped = row.classList.contains("overridden") && !p.overridden;
      if (document.activeElement !== input || dropped) {
        input.value = p.value;
        row.querySelector(".value").textContent = format(p.value);
      }
      row.classList.toggle("overridden", p.overridden);
      const override = row.querySelector(".override");
      override.textContent = "";
      if (p.overridden) {
        override.append(`the slider overrides the file's ${format(p.file)}`);
        const reset = button("reset", "back to the file's value", async () => {
          const answer = await post("/reset", { params: [p.name] });
          if (!answer.ok) hint(`not reset: ${answer.error}`);
        });
        reset.className = "reset";
        override.append(reset);
      }
    }
  }

  const format = (x) => (Math.abs(x) >= 1000 || x === Math.round(x) ? String(x) : x.toPrecision(3));

  // ---- compile warnings and the printability report ------------------------------------------
  let warningsKey = null;
  function showWarnings(warnings) {
    const key = JSON.stringify(warnings);
    if (key === warningsKey) return;
    warningsKey = key;
    const panel = $("warnings");
    panel.textContent = "";
    if (!warnings.length) return;
    const heading = document.createElement("h2");
    heading.textContent = `${warnings.length} warning${warnings.length === 1 ? "" : "s"}`;
    panel.append(heading);
    for (const w of warnings) {
      const item = document.createElement("div");
      item.className = "finding warning";
      item.textContent = w.line ? `line ${w.line}: ${w.message}` : w.message;
      item.title = "click for the source line";
      item.addEventListener("click", () => {
        const open = item.querySelector("pre");
        if (open) open.remove();
        else {
          const full = document.createElement("pre");
          full.textContent = w.text;
          item.append(full);
        }
      });
      panel.append(item);
    }
  }

  const report = { key: null, full: null, flagged: null };
  viewer.report = report;

  function showReport(summary) {
    const panel = $("report");
    const key = JSON.stringify(summary);
    if (key === report.key) return;
    report.key = key;
    report.full = null;
    panel.textContent = "";
    if (!summary) return;
    const heading = document.createElement("h2");
    heading.textContent = "printability";
    const status = document.createElement("div");
    status.id = "report-status";
    const findings = summary.findings || [];
    status.textContent =
      summary.status === "checking"
        ? "checking… (the mesh is shown meanwhile)"
        : summary.status === "done"
          ? findings.length
            ? `${findings.length} finding${findings.length === 1 ? "" : "s"} (striped faces)`
            : "no findings: printable as far as these checks go"
          : summary.note || summary.status;
    panel.append(heading, status);
    if (summary.can_check) {
      const check = button("check", "make the report now", async () => {
        const answer = await post("/check", { version: summary.version });
        if (!answer.ok) hint(`not checked: ${answer.error}`);
      });
      check.id = "report-check";
      panel.append(check);
    }
    for (const [index, f] of findings.entries()) {
      const item = document.createElement("div");
      item.className = `finding ${f.kind}`;
      item.dataset.check = f.check;
      item.append(f.message);
      const faces = document.createElement("div");
      faces.className = "faces";
      for (const face of f.faces) {
        const b = button(`${face}`, "look at this face", () => lookAtFinding(index, face));
        b.dataset.face = face;
        faces.append(b);
      }
      if (f.count > f.faces.length) faces.append(`… ${f.count.toLocaleString("en")} faces in all`);
      item.append(faces);
      item.addEventListener("click", () => lookAtFinding(index, f.faces[0]));
      panel.append(item);
    }
    if (summary.status === "done" && findings.length) fetchReport(summary.version);
  }

  async function fetchReport(version) {
    const reply = await fetch(`/report?v=${version}`, { cache: "no-store" });
    if (!reply.ok) return;
    const full = await reply.json();
    if (full.version !== version) return;
    report.full = full;
    flagFindings();
  }

  /** Stripe the report's defects on the result (the mesh they are of). */
  function flagFindings(extra) {
    if (!mesh) return;
    if (mesh.striped) clearFlag(2);
    mesh.striped = false;
    if (!report.full || viewer.shown.version !== report.full.version || scrub.position !== "end") return;
    for (const f of report.full.findings) {
      if (f.kind === "defect" || f === extra) {
        flagFaces(f.faces, 2, true);
        mesh.striped = true;
      }
    }
  }

  function lookAtFinding(index, face) {
    const go = () => {
      if (report.full) flagFindings(report.full.findings[index]);
      flyTo(face);
    };
    if (scrub.position !== "end") {
      scrub.position = "end";
      showScrub();
      pendingLook = go;
      wantMesh();
    } else go();
  }
  let pendingLook = null;

  // ---- repainting: select faces of the generation shown, paint them with a label ---------------
  function meshChanged() {
    $("selected").textContent = "";
    flagFindings();
    if (pendingLook && scrub.position === "end") {
      const go = pendingLook;
      pendingLook = null;
      go();
    }
  }

  function setSelected(faces, on) {
    const changed = [];
    for (const f of faces) {
      if (f < 0 || f >= mesh.meta.faces || mesh.selected[f] === (on ? 1 : 0)) continue;
      mesh.selected[f] = on ? 1 : 0;
      mesh.selectedCount += on ? 1 : -1;
      changed.push(f);
    }
    if (changed.length) flagFaces(changed, 1, on);
    const n = mesh.selectedCount;
    $("selected").textContent = n ? `${n.toLocaleString("en")} face${n === 1 ? "" : "s"} selected` : "";
    showPaint();
  }

  function selectedFaces() {
    const out = [];
    for (let f = 0; f < mesh.meta.faces; f++) if (mesh.selected[f]) out.push(f);
    return out;
  }
  viewer.selection = () => (mesh ? selectedFaces() : []);

  function selectWhere(test) {
    const faces = [];
    for (let f = 0; f < mesh.meta.faces; f++) if (!mesh.selected[f] && test(f)) faces.push(f);
    setSelected(faces, true);
  }

  function sameLabel() {
    const labels = new Set(selectedFaces().map((f) => mesh.arrays.face_label[f]));
    if (!labels.size) return hint("select a face first");
    selectWhere((f) => labels.has(mesh.arrays.face_label[f]));
  }

  async function provenance() {
    if (mesh.provenance) return mesh.provenance;
    const shown = viewer.shown;
    const reply = await fetch(`/mesh/provenance?g=${shown.generation}&v=${shown.version}`, { cache: "no-store" });
    if (!reply.ok) throw new Error((await reply.json()).error);
    if (Number(reply.headers.get("X-Facelsys-Version")) !== shown.version || viewer.shown !== shown) {
      throw new Error("the mesh changed meanwhile; try again");
    }
    const bytes = await reply.arrayBuffer();
    const n = mesh.meta.faces;
    mesh.provenance = { rule: new Int32Array(bytes, 0, n), generation: new Int32Array(bytes, 4 * n, n) };
    return mesh.provenance;
  }

  async function sameRule() {
    const chosen = selectedFaces();
    if (!chosen.length) return hint("select a face first");
    let made;
    try {
      made = await provenance();
    } catch (error) {
      return hint(`cannot select by rule: ${error.message}`);
    }
    // what made a face: its rule, or (rule -1) the seed or a global step of its generation
    const maker = (f) => (made.rule[f] >= 0 ? `r${made.rule[f]}` : `g${made.generation[f]}`);
    const makers = new Set(chosen.map(maker));
    selectWhere((f) => makers.has(maker(f)));
    const names = [...makers].map((key) => {
      const n = Number(key.slice(1));
      if (key[0] === "r") return `rule ${n + 1}: ${state.rules[n] || "?"}`;
      return n === 0 ? "the seed" : `the global steps of generation ${n}`;
    });
    hint(`faces made by ${names.join(", ")}`);
  }

  /** Faces that share a polygon edge, as CSR, made once per mesh when needed. */
  function neighbours() {
    if (mesh.neighbours) return mesh.neighbours;
    const { triangles, tri_face: triFace, tri_edges: triEdges } = mesh.arrays;
    const n = mesh.meta.vertices;
    const open = new Map(); // edge key -> the face on its other side, until that side comes
    const pairs = [];
    for (let t = 0; t < triFace.length; t++) {
      for (let k = 0; k < 3; k++) {
        if (!(triEdges[t] & (1 << k))) continue;
        const a = triangles[3 * t + k];
        const b = triangles[3 * t + ((k + 1) % 3)];
        const key = Math.min(a, b) * n + Math.max(a, b);
        const other = open.get(key);
        if (other === undefined) open.set(key, triFace[t]);
        else {
          pairs.push(other, triFace[t]);
          open.delete(key);
        }
      }
    }
    const offsets = new Uint32Array(mesh.meta.faces + 1);
    for (const f of pairs) offsets[f + 1]++;
    for (let f = 0; f < mesh.meta.faces; f++) offsets[f + 1] += offsets[f];
    const fill = offsets.slice(0, mesh.meta.faces);
    const list = new Uint32Array(pairs.length);
    for (let i = 0; i < pairs.length; i += 2) {
      list[fill[pairs[i]]++] = pairs[i + 1];
      list[fill[pairs[i + 1]]++] = pairs[i];
    }
    mesh.neighbours = { offsets, list };
    return mesh.neighbours;
  }

  function grow() {
    const chosen = selectedFaces();
    if (!chosen.length) return hint("select a face first");
    const { offsets, list } = neighbours();
    const more = [];
    for (const f of chosen) for (let i = offsets[f]; i < offsets[f + 1]; i++) more.push(list[i]);
    setSelected(more, true);
  }

  function clearSelection() {
    setSelected(selectedFaces(), false);
  }

  function showPaint() {
    if (!state) return;
    const select = $("paint-label");
    const key = JSON.stringify(state.paint_labels);
    if (select.dataset.key !== key) {
      const chosen = select.dataset.key ? select.value : null;
      select.textContent = "";
      for (const label of state.paint_labels || []) select.append(new Option(label.name, label.text));
      select.append(new Option("erase (back to the file's paint)", ""));
      if (chosen !== null && [...select.options].some((o) => o.value === chosen)) select.value = chosen;
      select.dataset.key = key;
    }
    const history = state.history || { undo: 0, redo: 0 };
    $("undo").disabled = !history.undo;
    $("redo").disabled = !history.redo;
    $("undo").textContent = history.undo ? `undo (${history.undo})` : "undo";
    $("redo").textContent = history.redo ? `redo (${history.redo})` : "redo";
    $("paint-apply").disabled = !(mesh && mesh.selectedCount && mesh.arrays.face_seed);
  }

  async function applyPaint() {
    if (!mesh || !mesh.selectedCount) return hint("select faces first");
    const faces = selectedFaces();
    const label = $("paint-label").value || null;
    const { version, generation } = viewer.shown;
    const answer = await post("/paint", { label, faces, generation, version });
    if (!answer.ok) return hint(`not painted: ${answer.error}`);
    const how = answer.lines === "paths" ? `by lineage path, at generation ${generation}` : "on the seed";
    hint(`painted ${answer.faces.toLocaleString("en")} face${answer.faces === 1 ? "" : "s"} ${label || "back"} (${how})`);
    clearSelection();
  }

  async function undoRedo(which) {
    const answer = await post(`/${which}`, {});
    hint(answer.ok ? `${which} done` : `not ${which === "undo" ? "undone" : "redone"}: ${answer.error}`);
  }

  $("select-label").addEventListener("click", sameLabel);
  $("select-rule").addEventListener("click", sameRule);
  $("select-grow").addEventListener("click", grow);
  $("select-clear").addEventListener("click", clearSelection);
  $("paint-apply").addEventListener("click", applyPaint);
  $("undo").addEventListener("click", () => undoRedo("undo"));
  $("redo").addEventListener("click", () => undoRedo("redo"));
  $("select-mode").addEventListener("change", () =>
    hint($("select-mode").checked ? "click or drag over faces to select them (alt: unselect); shift-drag turns the view" : ""),
  );

  listen();
})();
