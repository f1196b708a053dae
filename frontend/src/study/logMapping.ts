// The study's log mapping: where each scored column is in the robot's own logs (ROS 2 bags, .mat files).
// Everyone sees it; an operator edits it as JSON, tries it on a sample log and saves it (the server saves
// nothing when the sample does not read). The texts are pure functions (unit-tested in frontend/tests).

import type { Channel, LogCheck, LogMapping, LogMappingOut } from "../api-types";
import { ApiError, request } from "../api";
import { may } from "../access";
import { errorText, h } from "../ui";

const COLUMNS = ["t", "com_x", "com_z", "pitch", "foot_z_left", "foot_z_right", "contact_left", "contact_right"] as const;

/** Where one channel is read from, in words: the bag's topic and field and/or the MATLAB variable, its unit. */
export function channelText(ch: Channel | null | undefined): string {
  if (!ch) return "not mapped";
  const where: string[] = [];
  if (ch.topic) where.push(`${ch.topic} ${ch.field ?? ""}`.trim());
  if (ch.variable) where.push(ch.column != null ? `${ch.variable}(:, ${ch.column})` : ch.variable);
  const unit = ch.unit === "N" ? `force over ${ch.threshold ?? "?"} N` : ch.unit === "1" ? "flag" : ch.unit;
  return `${where.join(" | ") || "nowhere"} [${unit}${ch.sign === -1 ? ", sign flipped" : ""}]`;
}

/** The rows the panel shows: each column and where it is read from. */
export function mappingRows(mapping: LogMapping): [string, string][] {
  return COLUMNS.map((c) => [c, channelText(mapping[c])]);
}

/** A sample log's report, line by line: the verdict, what was found, what is missing. */
export function checkLines(check: LogCheck): string[] {
  const lines = [`${check.format}: ${check.ok ? `the scorer takes it (${check.samples} samples, ${(check.seconds ?? 0).toFixed(2)} s)` : `refused: ${check.error ?? "?"}`}`];
  for (const f of check.found ?? []) lines.push(`found ${f.column}: ${f.source} (${f.samples} samples, ${fmt(f.min)} to ${fmt(f.max)})`);
  for (const m of check.missing ?? []) lines.push(`missing ${m.column}: ${m.problem}`);
  return lines;
}

function fmt(v: number): string {
  return Number.isInteger(v) ? String(v) : v.toPrecision(4);
}

/** The panel, loaded on its own (it changes only when someone saves a mapping). */
export function logMappingPanel(studyId: number): HTMLElement {
  const table = h("table", { class: "log-mapping" });
  const status = h("p", { class: "muted", id: "log-mapping-status" });
  const report = h("pre", { id: "log-mapping-report", hidden: true });
  const panel = h("details", { class: "card", id: "log-mapping" },
    h("summary", {}, "Robot log mapping: where the scored columns are in the robot's bags and .mat files"),
    status, table, report);
  let current: LogMappingOut | null = null;
  let editor: HTMLTextAreaElement | null = null;

  const show = (out: LogMappingOut): void => {
    current = out;
    status.textContent = out.default ? "The default mapping (the layout `dogbo sim --log` writes)." : "The study's own mapping.";
    table.replaceChildren(h("tr", {}, h("th", {}, "column"), h("th", {}, "read from")),
      ...mappingRows(out.mapping).map(([c, text]) => h("tr", {}, h("td", {}, c), h("td", {}, text))));
    if (editor) editor.value = JSON.stringify(out.mapping, null, 2);
  };
  const showReport = (check: LogCheck | null | undefined, error = ""): void => {
    const lines = [...(error ? [error] : []), ...(check ? checkLines(check) : [])];
    report.textContent = lines.join("\n");
    report.hidden = lines.length === 0;
  };

  if (may("operate") || may("run")) {
    const sample = h("input", { type: "file", id: "log-mapping-sample", "aria-label": "sample log" });
    const check = h("button", { type: "button", class: "secondary", id: "log-mapping-check" }, "Check the sample");
    const controls = h("div", { class: "row" }, h("label", { for: sample.id }, "Sample log"), sample, check);
    check.addEventListener("click", async () => {
      const file = sample.files?.[0];
      if (!file) return showReport(null, "Choose a sample log first.");
      try {
        const form = new FormData();
        form.set("sample", file);
        if (editor) form.set("mapping", editor.value);
        showReport(await request<LogCheck>("POST", `/studies/${studyId}/log-mapping/check`, form));
      } catch (err) {
        showReport(null, errorText(err));
      }
    });
    if (may("operate")) {
      editor = h("textarea", { id: "log-mapping-json", rows: 12, spellcheck: false, "aria-label": "log mapping (JSON)" });
      const save = h("button", { type: "button", id: "log-mapping-save" }, "Save the mapping");
      const reset = h("button", { type: "button", class: "secondary", id: "log-mapping-default" }, "Back to the default");
      const send = async (mapping: string): Promise<void> => {
        if (!current) return;
        const form = new FormData();
        form.set("mapping", mapping);
        form.set("version", String(current.version));
        const file = sample.files?.[0];
        if (file) form.set("sample", file);
        try {
          const out = await request<LogMappingOut>("PUT", `/studies/${studyId}/log-mapping`, form);
          show(out);
          showReport(out.check, "Saved.");
        } catch (err) {
          const detail = err instanceof ApiError ? (err.detail.check as LogCheck | undefined) : undefined;
          showReport(detail, errorText(err)); // the JSON stays as typed: fix what the report names
        }
      };
      save.addEventListener("click", () => void send(editor!.value));
      reset.addEventListener("click", () => void send("null"));
      controls.append(save, reset);
      panel.append(h("label", { for: editor.id }, "Mapping (JSON; each column: topic and field for a bag, variable for a .mat file, unit, sign)"), editor);
    }
    panel.append(controls);
  }
  request<LogMappingOut>("GET", `/studies/${studyId}/log-mapping`).then(show, (err) => { status.textContent = errorText(err); });
  return panel;
}
