// Downloads of a plot as SVG (the element as drawn) or PNG (the same SVG drawn on a canvas at twice its size).

import { errorText, h, toast } from "../ui";

function save(blob: Blob, filename: string): void {
  const url = URL.createObjectURL(blob);
  const a = h("a", { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

export function svgText(svg: SVGSVGElement): string {
  return `<?xml version="1.0" encoding="UTF-8"?>\n${new XMLSerializer().serializeToString(svg)}`;
}

export async function pngBlob(svg: SVGSVGElement, scale = 2): Promise<Blob> {
  const box = svg.viewBox?.baseVal;
  const width = Number(svg.getAttribute("width")) || box?.width || 600, height = Number(svg.getAttribute("height")) || box?.height || 400;
  const url = URL.createObjectURL(new Blob([svgText(svg)], { type: "image/svg+xml" }));
  try {
    const img = new Image();
    img.src = url;
    await img.decode();
    const canvas = h("canvas", { width: width * scale, height: height * scale });
    const ctx = canvas.getContext("2d")!;
    ctx.scale(scale, scale);
    ctx.drawImage(img, 0, 0, width, height);
    return await new Promise<Blob>((resolve, reject) => canvas.toBlob((b) => (b ? resolve(b) : reject(new Error("the PNG could not be made"))), "image/png"));
  } finally {
    URL.revokeObjectURL(url);
  }
}

/** The study a download comes from: its name and id title the figure and name the file. */
export interface Source { id: number; name: string }

/** A file name part from free text: "Knee test #2" -> "knee_test_2". */
export function slug(text: string): string {
  return text.toLowerCase().normalize("NFKD").replace(/[\u0300-\u036f]/g, "").replace(/[^a-z0-9]+/g, "_").replace(/^_+|_+$/g, "").slice(0, 40) || "study";
}

export function downloadName(plot: string, source: Source | null): string {
  return source ? `study_${source.id}_${slug(source.name)}_${plot}` : plot;
}

/** The figure with a title line above it ("Knee test (study 12): Best cost so far"), so a saved file says what
 * it shows and where it comes from. */
export function titled(svg: SVGSVGElement, title: string): SVGSVGElement {
  const NS = "http://www.w3.org/2000/svg";
  const box = svg.viewBox?.baseVal;
  const width = Number(svg.getAttribute("width")) || box?.width || 600, height = Number(svg.getAttribute("height")) || box?.height || 400;
  const band = 24;
  const out = document.createElementNS(NS, "svg");
  for (const [k, v] of Object.entries({ xmlns: NS, width, height: height + band, viewBox: `0 0 ${width} ${height + band}` })) out.setAttribute(k, String(v));
  const bg = document.createElementNS(NS, "rect");
  for (const [k, v] of Object.entries({ x: 0, y: 0, width, height: height + band, fill: "#fff" })) bg.setAttribute(k, String(v));
  const text = document.createElementNS(NS, "text");
  for (const [k, v] of Object.entries({ x: 8, y: 17, "font-family": "system-ui, sans-serif", "font-size": 13, "font-weight": 600, fill: "#1f2933", class: "download-title" })) text.setAttribute(k, String(v));
  text.textContent = title;
  const inner = svg.cloneNode(true) as SVGSVGElement;
  inner.setAttribute("x", "0");
  inner.setAttribute("y", String(band));
  inner.setAttribute("width", String(width));
  inner.setAttribute("height", String(height));
  out.append(bg, text, inner);
  return out;
}

/** "PNG" and "SVG" buttons for the plot `current()` returns (it is redrawn as data comes, so looked up on click),
 * titled and named after the study `source()` (the plot's `caption` under its name). */
export function downloadButtons(current: () => SVGSVGElement | null, plot: string, caption = "",
                                source: () => Source | null = () => null): HTMLElement {
  const button = (format: "png" | "svg") => {
    const b = h("button", { type: "button", class: "secondary small download", "data-format": format, "aria-label": `download ${plot} as ${format.toUpperCase()}` }, format.toUpperCase());
    b.addEventListener("click", async () => {
      const drawn = current();
      if (!drawn) return;
      const from = source();
      const svg = from ? titled(drawn, `${from.name} (study ${from.id})${caption ? `: ${caption}` : ""}`) : drawn;
      const filename = downloadName(plot, from);
      try {
        if (format === "svg") save(new Blob([svgText(svg)], { type: "image/svg+xml" }), `${filename}.svg`);
        else save(await pngBlob(svg), `${filename}.png`);
      } catch (err) {
        toast(errorText(err), "error");
      }
    });
    return b;
  };
  return h("span", { class: "downloads" }, button("png"), button("svg"));
}
