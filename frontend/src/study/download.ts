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

/** "PNG" and "SVG" buttons for the plot `current()` returns (it is redrawn as data comes, so looked up on click). */
export function downloadButtons(current: () => SVGSVGElement | null, filename: string): HTMLElement {
  const button = (format: "png" | "svg") => {
    const b = h("button", { type: "button", class: "secondary small download", "data-format": format, "aria-label": `download ${filename} as ${format.toUpperCase()}` }, format.toUpperCase());
    b.addEventListener("click", async () => {
      const svg = current();
      if (!svg) return;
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
