// Small DOM helpers: elements, number formatting, toasts, and running an action with its error shown.

import { ApiError } from "./api";

type Child = Node | string | number | null | undefined | false;
type Attrs = Record<string, string | number | boolean | EventListener | null | undefined>;

export function h<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Attrs = {}, ...children: Child[]): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k.startsWith("on") && typeof v === "function") el.addEventListener(k.slice(2), v as EventListener);
    else if (k === "class") el.className = String(v);
    else if (v === true) el.setAttribute(k, "");
    else el.setAttribute(k, String(v));
  }
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : String(c));
  }
  return el;
}

export function fmt(v: number | null | undefined, digits = 2): string {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (Math.abs(v) >= 1000) return v.toFixed(0);
  return v.toFixed(digits);
}

export function toast(message: string, kind: "error" | "ok" = "ok"): void {
  const box = document.getElementById("toasts")!;
  const el = h("div", { class: `toast ${kind}`, role: kind === "error" ? "alert" : "status" }, message);
  box.append(el);
  setTimeout(() => el.remove(), kind === "error" ? 9000 : 3500);
}

export function errorText(err: unknown): string {
  if (err instanceof ApiError) {
    if (err.status === 409) return `Not done: ${err.message}`;
    if (err.status === 401) return "Your session has ended: sign in again.";
    if (err.status === 403) return `Not allowed: ${err.message}`;
    return err.message;
  }
  return err instanceof Error ? err.message : String(err);
}

/** Run a user action: disable the button meanwhile, show the server's message on failure. */
export async function act(button: HTMLButtonElement | null, run: () => Promise<unknown>, done?: string): Promise<boolean> {
  if (button) button.disabled = true;
  try {
    await run();
    if (done) toast(done);
    return true;
  } catch (err) {
    toast(errorText(err), "error");
    return false;
  } finally {
    if (button) button.disabled = false;
  }
}

/** A modal form: resolves with the form's values, or null when cancelled. */
export function ask(title: string, fields: { name: string; label: string; type?: string; options?: string[]; value?: string; required?: boolean }[]): Promise<Record<string, string> | null> {
  return new Promise((resolve) => {
    const form = h("form", { method: "dialog", class: "stack" }, h("h3", {}, title));
    for (const f of fields) {
      const id = `ask-${f.name}`;
      const input = f.options
        ? h("select", { id, name: f.name }, ...f.options.map((o) => h("option", { value: o, selected: o === f.value }, o)))
        : f.type === "textarea"
          ? h("textarea", { id, name: f.name, rows: 3, required: f.required ?? false })
          : h("input", { id, name: f.name, type: f.type ?? "text", value: f.value ?? "", required: f.required ?? false, step: "any" });
      form.append(h("label", { for: id }, f.label), input);
    }
    const dialog = h("dialog", {}, form);
    const cancel = h("button", { type: "button", class: "secondary" }, "Cancel");
    form.append(h("div", { class: "row" }, h("button", { type: "submit", value: "ok" }, "OK"), cancel));
    cancel.addEventListener("click", () => dialog.close("cancel"));
    dialog.addEventListener("close", () => {
      const values: Record<string, string> = {};
      new FormData(form).forEach((v, k) => (values[k] = String(v)));
      dialog.remove();
      resolve(dialog.returnValue === "ok" ? values : null);
    });
    document.body.append(dialog);
    dialog.showModal();
    (form.querySelector("input,select,textarea") as HTMLElement | null)?.focus();
  });
}
