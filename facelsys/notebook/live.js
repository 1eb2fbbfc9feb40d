// The front end of facelsys.notebook.live (an anywidget ES module): a slider per param, a
// generation slider, the error and warnings of the last run, and the mesh drawn by the
// browser viewer's own page (facelsys/viewer: page + viewer.js) in a sandboxed frame.
//
// The mesh arrives as the viewer's binary payload in the `payload` trait (a binary buffer
// of the widget protocol, a DataView here) and is posted, still binary, to the viewer's page
// (`page_head` + `page_tail`, loaded once with an empty mesh slot), which sets it in place.

function bytesOf(value) {
  if (!value) return new Uint8Array(0);
  if (value instanceof ArrayBuffer) return new Uint8Array(value);
  if (ArrayBuffer.isView(value)) return new Uint8Array(value.buffer, value.byteOffset, value.byteLength);
  return new Uint8Array(0);
}

// A power of ten that cuts the range in 100 to 1000 steps, so a slider's values are round.
const step = (range) => (range > 0 ? 10 ** Math.floor(Math.log10(range / 100)) : "any");
const format = (x) => (Math.abs(x) >= 1000 || x === Math.round(x) ? String(x) : x.toPrecision(3));

function element(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

function render({ model, el }) {
  const root = element("div", "facelsys-live");
  const header = element("div", "facelsys-live-header");
  const title = element("span", "facelsys-live-file", model.get("file"));
  const status = element("span", "facelsys-live-status");
  header.append(title, status);
  const controls = element("div", "facelsys-live-controls");
  const params = element("div", "facelsys-live-params");
  const generationRow = element("div", "facelsys-live-row facelsys-live-generation");
  const error = element("pre", "facelsys-live-error");
  const warnings = element("details", "facelsys-live-warnings");
  const warningsText = element("pre");
  warnings.append(element("summary", "", "warnings"), warningsText);
  const stage = element("div", "facelsys-live-stage");
  controls.append(params, generationRow);
  root.append(header, controls, error, warnings, stage);
  el.append(root);

  // ---- params: one slider each (a number field when the file gives no range) ------------
  let paramsKey = null;
  function showParams() {
    const list = model.get("params") || [];
    const key = JSON.stringify(list.map((p) => [p.name, p.low, p.high]));
    if (key !== paramsKey) {
      paramsKey = key;
      params.textContent = "";
      for (const p of list) params.append(paramRow(p));
    }
    for (const p of list) {
      const row = params.querySelector(`[data-name="${CSS.escape(p.name)}"]`);
      const input = row.querySelector("input");
      if (document.activeElement !== input) input.value = p.value;
      row.querySelector(".value").textContent = format(p.value);
      const overridden = p.name in (model.get("overrides") || {});
      row.classList.toggle("overridden", overridden);
      const reset = row.querySelector("button");
      reset.hidden = !overridden;
      reset.title = `back to the file's value, ${format(p.file)}`;
    }
  }

  function paramRow(p) {
    const row = element("div", "facelsys-live-row");
    row.dataset.name = p.name;
    const label = element("label", "name", p.name);
    const input = element("input");
    input.name = p.name;
    if (p.low !== null && p.high !== null) {
      Object.assign(input, { type: "range", min: p.low, max: p.high, step: step(p.high - p.low) });
    } else {
      Object.assign(input, { type: "number", step: "any" });
    }
    const value = element("span", "value");
    const reset = element("button", "reset", "reset");
    reset.type = "button";
    input.addEventListener("input", () => (value.textContent = format(Number(input.value))));
    input.addEventListener("change", () => {
      model.set("overrides", { ...model.get("overrides"), [p.name]: Number(input.value) });
      model.save_changes();
    });
    reset.addEventListener("click", () => {
      const overrides = { ...model.get("overrides") };
      delete overrides[p.name];
      model.set("overrides", overrides);
      model.save_changes();
    });
    row.append(label, input, value, reset);
    return row;
  }

  // ---- the generation slider: 0..N, each from the kept results --------------------------
  const generationLabel = element("label", "name", "generation");
  const generation = element("input");
  Object.assign(generation, { type: "range", min: 0, step: 1, name: "generation" });
  const generationValue = element("span", "value");
  generationRow.append(generationLabel, generation, generationValue);
  generation.addEventListener("input", () => (generationValue.textContent = generation.value));
  generation.addEventListener("change", () => {
    model.set("generation", Number(generation.value));
    model.save_changes();
  });
  function showGeneration() {
    generation.max = model.get("generations");
    generation.value = model.get("generation");
    generationValue.textContent = `${model.get("generation")} of ${model.get("generations")}`;
  }

  // ---- text: status, the error (located, as the compiler writes it), warnings ------------
  function showText() {
    status.textContent = model.get("status");
    error.textContent = model.get("error");
    error.hidden = !model.get("error");
    warningsText.textContent = model.get("warnings");
    warnings.hidden = !model.get("warnings");
  }

  // ---- the mesh, drawn by the viewer's page -----------------------------------------------
  // One frame, loaded once; each mesh is posted to it (a copy of the buffer, transferred),
  // and the viewer sets it in place, so the camera stays where the user turned it.
  const frame = element("iframe", "facelsys-live-view");
  frame.setAttribute("sandbox", "allow-scripts");
  let frameReady = false;
  let posted = 0;
  function showMesh() {
    const bytes = bytesOf(model.get("payload"));
    frame.title = `${model.get("file")}: ${model.get("status")}`;
    if (!bytes.length || !frameReady) return;
    const buffer = bytes.slice().buffer; // the model keeps its own bytes
    frame.contentWindow.postMessage({ type: "facelsys-mesh", id: ++posted, buffer }, "*", [buffer]);
  }
  function heard(event) {
    if (event.source !== frame.contentWindow || !event.data) return;
    if (event.data.type === "facelsys-ready") {
      frameReady = true;
      showMesh();
    } else if (event.data.type === "facelsys-shown") {
      root.dataset.shown = String(event.data.id);
    }
  }
  window.addEventListener("message", heard);
  frame.srcdoc = model.get("page_head") + model.get("page_tail");
  stage.append(frame);
  stage.style.height = `${model.get("height")}px`;

  const handlers = {
    "change:params": showParams,
    "change:overrides": showParams,
    "change:generation": showGeneration,
    "change:generations": showGeneration,
    "change:status": showText,
    "change:error": showText,
    "change:warnings": showText,
    "change:payload": showMesh,
  };
  for (const [event, handler] of Object.entries(handlers)) model.on(event, handler);
  showParams();
  showGeneration();
  showText();
  showMesh();
  return () => {
    for (const [event, handler] of Object.entries(handlers)) model.off(event, handler);
    window.removeEventListener("message", heard);
  };
}

export default { render };
