// The front end of bipedlab.widgets.canvas_view.FigureCanvasView (an anywidget ES module).
//
// A rasteriser of what matplotlib laid out, nothing more: the kernel sends the figure's static part as a
// PNG (only when the axis limits change), the legend rectangles to paste back over the moving artists,
// and the moving artists as draw operations whose coordinates are canvas pixels computed by matplotlib's
// own transforms (float32, one binary buffer). This file strokes, fills and writes them; it computes no
// plotting law of its own. The kernel switches to this view when render() says "ready"; until then, and
// in a front end without anywidget, the panel shows the PNG picture.

const backgrounds = new WeakMap();  // model -> {id, bitmap}: decoded once per background

function floats(view) {
  // a DataView over the message's buffer (maybe unaligned for float32): copy its bytes out
  if (!view || view.byteLength === 0) return new Float32Array(0);
  const bytes = new Uint8Array(view.buffer, view.byteOffset, view.byteLength).slice();
  return new Float32Array(bytes.buffer);
}

async function background(model) {
  const id = model.get("background_id");
  const cached = backgrounds.get(model);
  if (cached && cached.id === id) return cached.bitmap;
  const view = model.get("background");
  if (!view || view.byteLength === 0) return null;
  const blob = new Blob([new Uint8Array(view.buffer, view.byteOffset, view.byteLength)], {type: "image/png"});
  const bitmap = await createImageBitmap(blob);
  backgrounds.set(model, {id, bitmap});
  return bitmap;
}

function style(ctx, op) {
  ctx.lineWidth = op.width;
  ctx.lineCap = op.cap;
  ctx.lineJoin = op.join;
  ctx.setLineDash(op.dash || []);
  ctx.lineDashOffset = op.dash_offset || 0;
}

function clip(ctx, op) {
  if (op.clip) {
    ctx.beginPath();
    ctx.rect(op.clip[0], op.clip[1], op.clip[2], op.clip[3]);
    ctx.clip();
  }
}

// one polyline of n points from xy[start]: NaN breaks it (as matplotlib's paths do)
function polyline(ctx, xy, start, n) {
  let pen = false;
  for (let i = 0; i < n; i++) {
    const x = xy[start + 2 * i], y = xy[start + 2 * i + 1];
    if (Number.isNaN(x) || Number.isNaN(y)) { pen = false; continue; }
    if (pen) ctx.lineTo(x, y); else { ctx.moveTo(x, y); pen = true; }
  }
}

function draw(ctx, op, xy) {
  ctx.save();
  clip(ctx, op);
  if (op.kind === "paths") {
    // op.lengths[i] points from op.start on; stroke and/or fill colours per path (the last one repeats)
    style(ctx, op);
    let start = op.start;
    op.lengths.forEach((n, i) => {
      ctx.beginPath();
      polyline(ctx, xy, start, n);
      if (op.closed) ctx.closePath();
      if (op.fill && op.fill.length) { ctx.fillStyle = op.fill[Math.min(i, op.fill.length - 1)]; ctx.fill(); }
      if (op.stroke && op.stroke.length && op.width > 0) {
        ctx.strokeStyle = op.stroke[Math.min(i, op.stroke.length - 1)];
        ctx.stroke();
      }
      start += 2 * n;
    });
  } else if (op.kind === "markers") {
    // the marker's outline (pixel offsets from its centre, matplotlib's path of the marker) at each point
    ctx.lineWidth = op.width;
    ctx.lineJoin = op.join;
    ctx.setLineDash([]);
    for (let i = 0; i < op.count; i++) {
      const x = xy[op.start + 2 * i], y = xy[op.start + 2 * i + 1];
      if (Number.isNaN(x) || Number.isNaN(y)) continue;
      ctx.beginPath();
      for (const polygon of op.outline) {
        polygon.forEach(([dx, dy], k) => (k ? ctx.lineTo(x + dx, y + dy) : ctx.moveTo(x + dx, y + dy)));
        ctx.closePath();
      }
      if (op.fill) { ctx.fillStyle = op.fill; ctx.fill(); }
      if (op.stroke && op.width > 0) { ctx.strokeStyle = op.stroke; ctx.stroke(); }
    }
  } else if (op.kind === "text") {
    ctx.fillStyle = op.color;
    ctx.font = op.font;
    ctx.textAlign = op.align;
    ctx.textBaseline = op.baseline;
    ctx.translate(op.x, op.y);
    ctx.rotate(op.rotation);
    op.lines.forEach(([text, dy]) => ctx.fillText(text, 0, dy));
  }
  ctx.restore();
}

function render({model, el}) {
  // the panel's text read-out (HTML made by the kernel: bipedlab.widgets.rendering.readout_html), then the
  // picture: both change in the same task, so the browser lays out and renders them in one frame
  const readout = document.createElement("div");
  readout.className = "bipedlab-readout widget-html-content";
  el.appendChild(readout);
  const canvas = document.createElement("canvas");
  canvas.className = "bipedlab-canvas";
  el.appendChild(canvas);
  const ctx = canvas.getContext("2d");
  let drawing = Promise.resolve();
  let shownReadout = null, readoutLines = -1, readoutWidth = -1;
  // a new text only re-lays out the read-out itself: at a fixed height it is a layout boundary (contain:
  // strict), so the page around it, the whole notebook, is not laid out again. The height is measured again
  // when the number of lines changes, and when the width does (a narrower notebook may add a scroll bar)
  const fitReadout = () => {
    readout.style.height = "";
    readout.style.contain = "layout paint style";  // measured as it will be laid out: margins kept inside
    const box = readout.getBoundingClientRect();
    readout.style.height = `${box.height}px`;
    readout.style.contain = "strict";
    readoutWidth = box.width;
  };
  const resized = new ResizeObserver(() => {  // (its own height change comes back here too: same width)
    if (shownReadout !== null && Math.abs(readout.getBoundingClientRect().width - readoutWidth) > 0.5) fitReadout();
  });
  resized.observe(readout);

  const size = () => {
    const [w, h] = [model.get("width"), model.get("height")];
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    // at its own pixel size, shrunk (never stretched) when the notebook is narrower, as the PNG is shown
    canvas.style.width = `${w}px`;
    canvas.style.maxWidth = "100%";
    canvas.style.height = "auto";
  };

  const paint = async () => {
    size();
    const bitmap = await background(model);
    const html = model.get("readout");
    if (html !== shownReadout) {
      readout.innerHTML = html;
      const lines = html.split("\n").length;
      if (lines !== readoutLines) { fitReadout(); readoutLines = lines; }
      shownReadout = html;
    }
    const xy = floats(model.get("coords"));
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (bitmap) ctx.drawImage(bitmap, 0, 0);
    for (const op of model.get("scene")) draw(ctx, op, xy);
    if (bitmap) {  // the legends stay on top of the moving artists: pasted back from the background
      for (const [x, y, w, h] of model.get("overlays")) ctx.drawImage(bitmap, x, y, w, h, x, y, w, h);
    }
    canvas.dataset.frame = String(model.get("frame"));  // for the browser test's probe: a new picture
  };
  // one paint at a time, in order (a background decode is asynchronous)
  const schedule = () => { drawing = drawing.then(paint, paint); };
  model.on("change:frame", schedule);
  schedule();
  model.send({event: "ready"});
  return () => { model.off("change:frame", schedule); resized.disconnect(); };
}

export default { render };
