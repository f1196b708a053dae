// The 3-D view embedded in the study page: a trial's simulated preview or robot run, replayed by the server's
// viser scene server through this server's own port (the same sign-in). Each browser gets a scene of its own,
// so what one operator plays or scrubs no other browser sees.

import { type Trial, request } from "../api";
import { errorText, h, toast } from "../ui";

export type ReplaySource = "preview" | "robot";

export class ViewerPanel {
  readonly element = h("section", { class: "card", id: "viewer-panel", hidden: true });
  private shown = "";

  /** Show the trial's replay, after the server confirmed it has one (else say why). */
  async open(trial: Trial, source: ReplaySource): Promise<void> {
    try {
      const r = await request<{ path: string; url: string }>("POST", `/trials/${trial.id}/viewer?source=${source}`);
      if (r.path === this.shown) { this.element.scrollIntoView({ block: "nearest" }); return; }
      this.shown = r.path;
      const what = source === "preview" ? "simulated preview" : "robot run";
      const close = h("button", { type: "button", class: "secondary", id: "viewer-close" }, "Close");
      close.addEventListener("click", () => this.close());
      this.element.replaceChildren(
        h("div", { class: "row spread" },
          h("h2", { id: "viewer-title" }, `3-D: trial ${trial.number}, ${what}`),
          h("div", { class: "row" }, h("a", { href: r.path, target: "_blank", rel: "noopener" }, "Open in its own tab"), close)),
        h("p", { class: "muted" }, "Play, pause, scrub and change the speed in the view's panel; drag to turn the camera. Only this browser sees what you do here."),
        h("iframe", { id: "viewer-frame", src: r.path, title: `3-D view of trial ${trial.number}`, loading: "lazy" }));
      this.element.hidden = false;
      this.element.scrollIntoView({ block: "nearest" });
    } catch (err) {
      toast(errorText(err), "error");
    }
  }

  /** Remove the view (its websocket closes with the frame, and the server drops the scene). */
  close(): void {
    this.shown = "";
    this.element.replaceChildren();
    this.element.hidden = true;
  }
}
