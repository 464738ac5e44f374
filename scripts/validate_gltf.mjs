// Validate .glb/.gltf files with the Khronos glTF validator (npm gltf-validator, pinned in
// scripts/package.json and installed into ./node_modules by scripts/setup).
// Usage: node scripts/validate_gltf.mjs FILE...
// Prints errors/warnings/infos per file (and each error and warning); exits non-zero unless every
// file has zero errors.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
// Resolve the validator from the repository root's node_modules.
const require = createRequire(path.join(here, "..", "package.json"));
const validator = require("gltf-validator");

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node scripts/validate_gltf.mjs FILE...");
  process.exit(2);
}
let failed = 0;
for (const f of files) {
  let report;
  try {
    report = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), {
      uri: f,
      maxIssues: 1000,
    });
  } catch (e) {
    console.error(`${f}: validator failed: ${e}`);
    failed++;
    continue;
  }
  const i = report.issues;
  console.log(
    `${f}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`
  );
  let shown = 0;
  for (const m of i.messages) {
    if (m.severity <= 1 && shown++ < 20) {
      const kind = m.severity === 0 ? "error" : "warning";
      console.log(`  ${kind} ${m.code} at ${m.pointer ?? ""}: ${m.message}`);
    }
  }
  if (i.numErrors !== 0) failed++;
}
process.exit(failed === 0 ? 0 : 1);
