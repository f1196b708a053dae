import { defineConfig } from "vite";

// The backend serves dist/ at / and dist/assets at /assets; in development, `npx vite` proxies the API.
export default defineConfig({
  base: "/",
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 2000 },
  server: { proxy: { "/api": "http://127.0.0.1:8000", "/login": "http://127.0.0.1:8000" } },
});
