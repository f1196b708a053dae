// node --import ./tests/register.mjs: installs resolve.mjs before the tests load.
import { register } from "node:module";

register("./resolve.mjs", import.meta.url);
