// The single-page app: a hash router over the sign-in, studies and study pages.

import "./style.css";
import { ApiError, api } from "./api";
import { renderSignIn } from "./pages/signin";
import { renderStudies } from "./pages/studies";
import { renderStudy } from "./study/page";

let teardown: (() => void) | null = null;
let generation = 0;

// Each route renders into its own container; a navigation made while one is still loading replaces it, and
// the stale one finishes into a detached element (its live updates stopped at once).
async function route(): Promise<void> {
  const mine = ++generation;
  teardown?.();
  teardown = null;
  const view = document.createElement("div");
  document.getElementById("app")!.replaceChildren(view);
  try {
    const me = await api.me();
    document.getElementById("whoami")!.textContent = `${me.name} (${me.role})`;
  } catch (err) {
    if (err instanceof ApiError && err.status === 401) {
      if (mine === generation) renderSignIn(view, () => void route());
      return;
    }
    view.append(String(err instanceof Error ? err.message : err));
    return;
  }
  if (mine !== generation) return;
  const m = location.hash.match(/^#\/studies\/(\d+)/);
  if (m) {
    const stop = await renderStudy(view, Number(m[1]));
    if (mine === generation) teardown = stop;
    else stop();
  } else await renderStudies(view);
}

window.addEventListener("hashchange", () => void route());
void route();
