// The operator's own controller as a trial: a form with one field per parameter (its unit and the safe box
// beside it), kept open with the server's message when the values are refused, so nothing typed is lost.

import { type SpaceInfo, type Study, type Trial, api } from "../api";
import { errorText, h } from "../ui";
import { fmtParam } from "../numbers";

/** Ask for a manual trial's parameters and create it; resolves with the trial, or null when cancelled. */
export function manualTrialDialog(study: Study, space: SpaceInfo, start: number[]): Promise<Trial | null> {
  return new Promise((resolve) => {
    const inputs = study.parameter_names.map((name, i) => {
      const unit = space.units?.[i] ?? "";
      const lo = study.safe_lower[i], hi = study.safe_upper[i];
      const rounded = fmtParam(start[i], space.lower[i], space.upper[i]);
      const inBox = Number(rounded) >= lo && Number(rounded) <= hi; // rounding must not step out of the box
      const input = h("input", { id: `manual-${i}`, name, type: "number", step: "any", required: true,
        value: inBox ? rounded : String(start[i]), title: space.descriptions?.[i] ?? name });
      const label = h("label", { for: input.id }, unit ? `${name} (${unit})` : name);
      const box = h("small", { class: "muted" }, `safe ${fmtParam(lo, space.lower[i], space.upper[i])} to ${fmtParam(hi, space.lower[i], space.upper[i])}`);
      return { input, field: h("div", { class: "field" }, label, input, box) };
    });
    const notes = h("textarea", { id: "manual-notes", name: "notes", rows: 2 });
    const error = h("p", { class: "error", role: "alert", id: "manual-error" });
    const submit = h("button", { type: "submit", id: "manual-submit" }, "Add the trial");
    const cancel = h("button", { type: "button", class: "secondary" }, "Cancel");
    const form = h("form", { class: "stack", id: "manual-form" },
      h("h3", {}, "A manual trial: your own controller"),
      h("p", { class: "muted" }, "It is previewed, approved, run and scored like any trial, inside the safe box."),
      h("div", { class: "form-grid" }, ...inputs.map((x) => x.field)),
      h("label", { for: notes.id }, "Notes"), notes, error, h("div", { class: "row" }, submit, cancel));
    const dialog = h("dialog", { id: "manual-dialog" }, form);
    let made: Trial | null = null;
    form.addEventListener("submit", async (e) => {
      e.preventDefault();
      error.textContent = "";
      submit.disabled = true;
      try {
        made = await api.addManualTrial(study.id, inputs.map((x) => Number(x.input.value)), notes.value);
        dialog.close();
      } catch (err) {
        error.textContent = errorText(err); // the values stay as typed: fix the one named and send again
      } finally {
        submit.disabled = false;
      }
    });
    cancel.addEventListener("click", () => dialog.close());
    dialog.addEventListener("close", () => {
      dialog.remove();
      resolve(made);
    });
    document.body.append(dialog);
    dialog.showModal();
    inputs[0]?.input.focus();
  });
}
