// The study's report (#/studies/ID/report): the server's one-page HTML (GET /studies/{id}/report), shown as it
// prints, with Print and Download. `dogbo study report ID` writes the same page.

import { api } from "../api";
import { errorText, h } from "../ui";

export function reportHash(study: number): string {
  return `#/studies/${study}/report`;
}

export function reportRoute(hash: string): number | null {
  const m = hash.match(/^#\/studies\/(\d+)\/report\/?$/);
  return m ? Number(m[1]) : null;
}

export async function renderReport(root: HTMLElement, id: number): Promise<void> {
  const frame = h("iframe", { id: "report-frame", title: `report of study ${id}`, class: "report-frame" }) as HTMLIFrameElement;
  const print = h("button", { type: "button", id: "report-print", disabled: true }, "Print or save as PDF");
  const download = h("a", { id: "report-download", class: "button secondary", hidden: true }, "Download HTML");
  root.append(h("div", { class: "row spread" },
    h("a", { href: `#/studies/${id}`, id: "report-back" }, "← back to the study"),
    h("div", { class: "row" }, print, download)), frame);
  let page: string;
  try {
    page = await api.report(id);
  } catch (err) {
    root.append(h("p", { class: "error", id: "report-error" }, errorText(err)));
    return;
  }
  // The page names its own file (study_ID_NAME_report.html), as the server's download does.
  const title = /<h1 id=report-title>([^<]*)<\/h1>/.exec(page)?.[1] ?? `Study ${id}`;
  document.title = `${title.replace(/&#x27;/g, "'").replace(/&amp;/g, "&")} · report`;
  download.setAttribute("href", URL.createObjectURL(new Blob([page], { type: "text/html" })));
  download.setAttribute("download", downloadName(id, page));
  download.hidden = false;
  frame.addEventListener("load", () => {
    const doc = frame.contentDocument;
    if (doc) frame.style.height = `${doc.documentElement.scrollHeight + 24}px`;
    print.disabled = false;
  });
  print.addEventListener("click", () => frame.contentWindow?.print());
  frame.srcdoc = page;
}

function downloadName(id: number, page: string): string {
  return /data-file="([^"]+)"/.exec(page)?.[1] ?? `study_${id}_report.html`;
}
