// The single-page app: a hash router over the sign-in, studies and study pages.

import "./style.css";
import { setPermissions } from "./access";
import { ApiError, api, setToken } from "./api";
import { renderSignIn } from "./pages/signin";
import { renderReport, reportRoute } from "./pages/report";
import { renderStudies } from "./pages/studies";
import { renderStudy } from "./study/page";
import { studyRoute } from "./study/pageState";
import { act } from "./ui";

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
    setPermissions(me.permissions);
    signOutButton().hidden = false;
  } catch (err) {
    if (err instanceof ApiError && err.status === 401) {
      setPermissions([]);
      document.getElementById("whoami")!.textContent = "";
      signOutButton().hidden = true;
      if (mine === generation) renderSignIn(view, () => void route());
      return;
    }
    view.append(String(err instanceof Error ? err.message : err));
    return;
  }
  if (mine !== generation) return;
  const report = reportRoute(location.hash);
  const m = studyRoute(location.hash);
  if (report !== null) await renderReport(view, report);
  else if (m) {
    const stop = await renderStudy(view, m.study, m.trial);
    if (mine === generation) teardown = stop;
    else stop();
  } else await renderStudies(view);
}

/** Sign out of a shared tablet: the server ends this browser's session (its cookie no longer works). */
function signOutButton(): HTMLButtonElement {
  let button = document.getElementById("sign-out") as HTMLButtonElement | null;
  if (button) return button;
  button = document.createElement("button");
  Object.assign(button, { type: "button", id: "sign-out", className: "secondary", textContent: "Sign out", hidden: true,
    title: "End this browser's sign-in on the server (an API token pasted here is revoked with it)" });
  button.addEventListener("click", () => void act(button, async () => {
    await api.logout();
    setToken(null);
    location.hash = "#/";
    await route();
  }));
  document.querySelector(".topbar")!.append(button);
  return button;
}

window.addEventListener("hashchange", () => void route());
void route();
