// The single-page app: a hash router over the sign-in, studies and study pages.

import "./style.css";
import { ApiError, api } from "./api";
import { renderSignIn } from "./pages/signin";
import { renderStudies } from "./pages/studies";
import { renderStudy } from "./study/page";

let teardown: (() => void) | null = null;

async function route(): Promise<void> {
  teardown?.();
  teardown = null;
  const app = document.getElementById("app")!;
  app.replaceChildren();
  try {
    const me = await api.me();
    document.getElementById("whoami")!.textContent = `${me.name} (${me.role})`;
  } catch (err) {
    if (err instanceof ApiError && err.status === 401) {
      renderSignIn(app, () => void route());
      return;
    }
    app.append(String(err instanceof Error ? err.message : err));
    return;
  }
  const m = location.hash.match(/^#\/studies\/(\d+)/);
  if (m) teardown = await renderStudy(app, Number(m[1]));
  else await renderStudies(app);
}

window.addEventListener("hashchange", () => void route());
void route();
