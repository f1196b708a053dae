// The studies list and the create-study form.

import { may } from "../access";
import { ApiError, type Meta, type Study, type StudyCreate, api } from "../api";
import { type Problems, boundValue, durationText, formProblems, serverProblems, shownBound } from "./studyForm";
import { errorText, fmt, h } from "../ui";

export async function renderStudies(root: HTMLElement): Promise<void> {
  const showArchived = sessionStorage.getItem("dogbo.showArchived") === "1";
  const [studies, meta, grids] = await Promise.all([api.studies(showArchived), api.meta(), api.grids()]);
  const toggle = h("input", { type: "checkbox", id: "show-archived", checked: showArchived });
  toggle.addEventListener("change", () => {
    sessionStorage.setItem("dogbo.showArchived", toggle.checked ? "1" : "0");
    root.replaceChildren();
    void renderStudies(root);
  });
  root.append(h("div", { class: "row spread" }, h("h1", {}, "Studies"),
    h("label", { for: toggle.id }, toggle, " show archived")), h("section", { class: "card" }, studiesTable(studies)),
    // Creating a study is an operator's: others see the list only.
    may("operate") ? createForm(meta, grids) : h("p", { class: "muted", id: "read-only" }, "Studies are created by an operator."));
}

function studiesTable(studies: Study[]): HTMLElement {
  if (!studies.length) return h("p", { class: "muted" }, "No studies yet: create one below.");
  const rows = studies.map((s) => {
    const counts = Object.entries(s.trial_counts).map(([k, v]) => `${v} ${k}`).join(", ") || "no trials";
    return h(
      "tr",
      {},
      h("td", {}, h("a", { href: `#/studies/${s.id}` }, s.name)),
      h("td", {}, s.space),
      h("td", {}, s.kernel),
      h("td", {}, h("span", { class: `badge ${s.status}` }, s.status)),
      h("td", {}, counts),
      h("td", { class: "num" }, fmt(s.best_cost)),
    );
  });
  return h("div", { class: "table-scroll" }, h(
    "table",
    { class: "table", id: "studies" },
    h("thead", {}, h("tr", {}, ...["study", "space", "kernel", "status", "trials", "best cost"].map((c) => h("th", {}, c)))),
    h("tbody", {}, ...rows),
  ));
}

function createForm(meta: Meta,
                    grids: { id: number; space: string; size: number; status: string }[]): HTMLElement {
  const spaceNames = Object.keys(meta.spaces);
  const field = (label: string, input: HTMLElement, hint?: string | HTMLElement) => {
    input.id = `new-${input.getAttribute("name")}`;
    return h("div", { class: "field", "data-field": input.getAttribute("name") }, h("label", { for: input.id }, label), input,
      hint ? (typeof hint === "string" ? h("small", { class: "muted" }, hint) : hint) : null);
  };
  // A select's one-line explanation of the option chosen (GET /spaces "choices"), kept up to date.
  const explained = (select: HTMLSelectElement, kind: string): HTMLElement => {
    const line = h("small", { class: "muted explain-choice", id: `explain-${kind}` });
    const update = () => { line.textContent = meta.choices?.[kind]?.[select.value] ?? ""; };
    select.addEventListener("change", update);
    update();
    return line;
  };
  const name = h("input", { name: "name", required: true, placeholder: "e.g. 5-D, new feet" });
  const space = h("select", { name: "space" }, ...spaceNames.map((s) => h("option", { value: s }, s)));
  const profile = h("input", { name: "profile", value: "paper5d", list: "profiles" });
  const profiles = h("datalist", { id: "profiles" }, ...Object.entries(meta.profiles).map(([k, v]) => h("option", { value: k }, v)));
  const seconds = h("input", { name: "seconds", type: "number", value: "30", min: "1", max: "120", step: "any" });
  // The server's registries (GET /spaces "choices"), its defaults chosen.
  const choice = (kind: string) => h("select", { name: kind }, ...Object.keys(meta.choices[kind] ?? {}).map((k) =>
    h("option", { value: k, selected: k === meta.defaults[kind] }, k)));
  const cost = choice("cost_kind");
  const kernel = choice("kernel");
  const acquisition = choice("acquisition");
  const hyper = choice("hyper_policy");
  const initial = h("input", { name: "initial_random", type: "number", value: "0", min: "0" });
  const startDefaults = h("input", { name: "baseline_default", type: "checkbox", checked: true });
  const baselines = h("input", { name: "baselines", placeholder: "e.g. 0.16,0.3,0.1,-1000,-150; one vector per ';'" });
  const neighbourhood = h("input", { name: "neighbourhood", type: "number", value: "120", min: "0", max: "1000" });
  const budget = h("input", { name: "trial_budget", type: "number", value: "20", min: "1" });
  const fallRisk = h("input", { name: "fall_risk", type: "number", value: "10", min: "0", max: "100", step: "any" });
  const seed = h("input", { name: "seed", type: "number", value: "0", min: "0" });
  const gridChoice = h("select", { name: "grid_choice" });
  const gridSize = h("input", { name: "grid_size", type: "number", value: "1000", min: "1" });
  const gridSeconds = h("input", { name: "grid_seconds", type: "number", value: "3.5", step: "any", min: "0.1" });
  const gridVariants = h("input", { name: "grid_variants", type: "number", value: "8", min: "0", max: "64", step: "1" });
  const robot = h("select", { name: "robot" }, h("option", { value: "hardware" }, "hardware"), h("option", { value: "stand-in" }, "stand-in (simulated robot)"));
  const perturbed = h("input", { name: "perturbed_seed", type: "number", value: "1", min: "0" });
  const box = h("div", { class: "box-grid" });
  const error = h("p", { class: "error", role: "alert" });

  const refreshSpace = () => {
    const sp = meta.spaces[space.value];
    profile.value = sp.suggested.profile;
    seconds.value = String(sp.suggested.seconds);
    gridSeconds.value = String(sp.suggested.grid_seconds);
    box.replaceChildren(
      h("span", { class: "muted" }, "parameter"), h("span", { class: "muted" }, "safe lower"), h("span", { class: "muted" }, "safe upper"),
      ...sp.names.flatMap((n, i) => [
        h("span", { title: sp.descriptions[i] }, sp.units[i] ? `${n} (${sp.units[i]})` : n),
        h("input", { name: `lo_${i}`, id: `new-lo_${i}`, type: "number", step: "any", value: shownBound(sp.lower[i]), "aria-label": `${n} safe lower` }),
        h("input", { name: `hi_${i}`, id: `new-hi_${i}`, type: "number", step: "any", value: shownBound(sp.upper[i]), "aria-label": `${n} safe upper` }),
      ]),
    );
    // The VNMC's defaults fall by design (its centre is a start, not a walker): no baseline trial of them unless asked.
    (startDefaults as HTMLInputElement).checked = sp.controller !== "vnmc";
    gridChoice.replaceChildren(
      h("option", { value: "new" }, "build a new grid"),
      // A cancelled grid is never built, so a study could not propose from it.
      ...grids.filter((g) => g.space === space.value && g.status !== "cancelled").map((g) => h("option", { value: String(g.id) }, `grid ${g.id}: ${g.size} points (${g.status})`)),
    );
  };
  space.addEventListener("change", refreshSpace);
  refreshSpace();

  // The new grid's build time at this server's measured pace, as its size, length or variants change.
  const estimateLine = h("small", { class: "muted", id: "grid-estimate" });
  let asked = 0;
  const estimateBuild = async () => {
    const mine = ++asked;
    if (gridChoice.value !== "new") { estimateLine.textContent = ""; return; }
    const q = { space: space.value, size: Number(gridSize.value), seconds: Number(gridSeconds.value), variants: Number(gridVariants.value) };
    if (![q.size, q.seconds, q.variants].every(Number.isFinite) || q.size < 1 || q.seconds <= 0) { estimateLine.textContent = ""; return; }
    const e = await api.gridEstimate(q).catch(() => null);
    if (mine !== asked) return;
    estimateLine.textContent = e ? `build time ${durationText(e.seconds)} (${e.basis})` : "";
  };
  for (const input of [space, gridChoice, gridSize, gridSeconds, gridVariants]) input.addEventListener("change", () => void estimateBuild());
  for (const input of [gridSize, gridSeconds, gridVariants]) input.addEventListener("input", () => void estimateBuild());
  void estimateBuild();

  const submit = h("button", { type: "submit" }, "Create study");
  const form = h(
    "form",
    { class: "card stack", id: "create-study", novalidate: true },
    h("h2", {}, "New study"),
    h("div", { class: "form-grid" },
      field("Name", name), field("Controller space", space), field("Speed profile", profile, "named, or e.g. 0.4x15,1.0x15"),
      field("Trial length (s)", seconds), field("Cost", cost, explained(cost, "cost_kind")), field("Kernel", kernel, explained(kernel, "kernel")),
      field("Acquisition", acquisition, explained(acquisition, "acquisition")),
      field("Hyperparameters", hyper, explained(hyper, "hyper_policy")), field("Random initial trials", initial, "0: start from the grid's best-phi point"),
      field("Start from the space's defaults", startDefaults, "trial #1: the hand-tuned controller"),
      field("Known controllers", baselines, "run first, as baseline trials"),
      field("Simulations around each known controller", neighbourhood, "the simulator's search for improvements on it; 0: none"),
      field("Trial budget", budget),
      field("Fall risk a proposal may carry (%)", fallRisk, "predicted fall on the robot; over it: a warning and a second click to approve; 100: no limit"),
      field("Seed", seed), field("Grid", gridChoice), field("New grid: points", gridSize, estimateLine),
      field("New grid: seconds per run", gridSeconds),
      field("New grid: model variants per walker", gridVariants, "a robust table: each walker also run on this many robots it may be (about 3x the build time at 8); 0: the model only"),
      field("Robot", robot), field("Stand-in: perturbation seed", perturbed)),
    h("fieldset", {}, h("legend", {}, "Safe box (no proposal leaves it)"), box),
    profiles,
    submit,
    error,
  );
  /** Each problem at its field (marked, and its line under it); the count at the form's foot, once. */
  const showProblems = (problems: Problems) => {
    for (const el of form.querySelectorAll(".invalid")) el.classList.remove("invalid");
    for (const el of form.querySelectorAll(".field-error")) el.remove();
    for (const [fieldName, text] of Object.entries(problems)) {
      if (fieldName === "form") continue;
      const input = form.querySelector<HTMLElement>(`#new-${fieldName}`);
      if (!input) { problems.form = problems.form ? `${problems.form}; ${text}` : text; continue; }
      input.classList.add("invalid");
      input.setAttribute("aria-invalid", "true");
      const where = input.closest(".field") ?? input;
      where.classList.add("invalid");
      const line = h("small", { class: "error field-error", id: `err-${fieldName}` }, text);
      if (input.closest(".box-grid")) box.after(line); else where.append(line);
    }
    const count = Object.keys(problems).filter((k) => k !== "form").length;
    error.textContent = [count ? `${count} field${count === 1 ? "" : "s"} to fix (marked above).` : "", problems.form ?? ""].filter(Boolean).join(" ");
    form.querySelector<HTMLElement>(".invalid input, input.invalid, select.invalid")?.focus();
  };
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const sp = meta.spaces[space.value];
    const values = new FormData(form);
    const lower = sp.names.map((_, i) => boundValue(String(values.get(`lo_${i}`) ?? ""), sp.lower[i]));
    const upper = sp.names.map((_, i) => boundValue(String(values.get(`hi_${i}`) ?? ""), sp.upper[i]));
    const problems = formProblems({ name: (name as HTMLInputElement).value, seconds: (seconds as HTMLInputElement).value,
      budget: (budget as HTMLInputElement).value, fallRisk: (fallRisk as HTMLInputElement).value,
      neighbourhood: (neighbourhood as HTMLInputElement).value, initial: (initial as HTMLInputElement).value, seed: (seed as HTMLInputElement).value,
      newGrid: gridChoice.value === "new", gridSize: (gridSize as HTMLInputElement).value, gridSeconds: (gridSeconds as HTMLInputElement).value,
      gridVariants: (gridVariants as HTMLInputElement).value, lower, upper, spaceLower: sp.lower, spaceUpper: sp.upper, names: sp.names,
      baselines: (baselines as HTMLInputElement).value });
    showProblems(problems);
    if (Object.keys(problems).length) return;
    const spec: Record<string, unknown> = {
      name: name.value, space: space.value, profile: profile.value, seconds: Number(seconds.value), cost_kind: cost.value,
      kernel: kernel.value, acquisition: acquisition.value, hyper_policy: hyper.value, initial_random: Number(initial.value),
      trial_budget: Number(budget.value), fall_risk: Number((fallRisk as HTMLInputElement).value) / 100, seed: Number(seed.value),
      neighbourhood: Number(neighbourhood.value), safe_lower: lower, safe_upper: upper,
      robot: robot.value === "hardware" ? { kind: "hardware" } : { kind: "stand-in", perturbed_seed: Number(perturbed.value) },
    };
    const known: ("default" | number[])[] = (startDefaults as HTMLInputElement).checked ? ["default"] : [];
    for (const text of (baselines as HTMLInputElement).value.split(";").map((v) => v.trim()).filter(Boolean)) {
      known.push(text.split(",").map((v) => Number(v.trim())));
    }
    spec.baselines = known;
    if (gridChoice.value === "new") {
      spec.grid = { space: space.value, size: Number(gridSize.value), seconds: Number(gridSeconds.value), variants: Number(gridVariants.value) };
    }
    else spec.grid_id = Number(gridChoice.value);
    (submit as HTMLButtonElement).disabled = true;
    try {
      const study = await api.createStudy(spec as unknown as StudyCreate);  // the server checks it, field by field
      location.hash = `#/studies/${study.id}`;
    } catch (err) {
      // The server's problems at their fields, as the form's own (not again in a toast).
      const listed = err instanceof ApiError && Array.isArray(err.detail.problems) ? err.detail.problems as string[] : null;
      showProblems(listed ? serverProblems(listed) : { form: errorText(err) });
    } finally {
      (submit as HTMLButtonElement).disabled = false;
    }
  });
  return form;
}
