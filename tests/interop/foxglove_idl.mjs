// Foxglove's schemas in OMG IDL, as @foxglove/schemas (the version package.json pins) generates
// them: the closure of foxglove::SceneUpdate, one file per type, as idl/foxglove/ holds them.
//   node foxglove_idl.mjs --write DIR   writes DIR/<Type>.idl (how idl/foxglove/ was made)
//   node foxglove_idl.mjs --check DIR   exits 1 naming each file of DIR that differs or is missing
import { readFileSync, writeFileSync, existsSync, readdirSync } from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const { foxgloveMessageSchemas, foxgloveEnumSchemas } = require("@foxglove/schemas/internal");
const { generateOmgIdl, omgIdlMessageSchemaName } = require("@foxglove/schemas/dist/internal/generateOmgIdl.js");

const [mode, dir] = process.argv.slice(2);
if ((mode !== "--write" && mode !== "--check") || !dir) {
  console.error("usage: node foxglove_idl.mjs --write|--check DIR");
  process.exit(2);
}
const byName = {};
for (const s of [...Object.values(foxgloveMessageSchemas), ...Object.values(foxgloveEnumSchemas)])
  byName[s.type === "message" ? omgIdlMessageSchemaName(s) : s.name] = s;
const needed = new Set();
function visit(name) {
  if (needed.has(name)) return;
  needed.add(name);
  const schema = byName[name];
  if (schema.type !== "message") return;
  for (const f of schema.fields) {
    if (f.type.type === "nested") visit(omgIdlMessageSchemaName(f.type.schema));
    if (f.type.type === "enum") visit(f.type.enum.name);
  }
}
visit("SceneUpdate");
let problems = 0;
for (const name of [...needed].sort()) {
  const path = `${dir}/${name}.idl`;
  const text = generateOmgIdl(byName[name]);
  if (mode === "--write") {
    writeFileSync(path, text);
  } else if (!existsSync(path) || readFileSync(path, "utf8") !== text) {
    console.error(`${path}: not what @foxglove/schemas generates for foxglove::${name}`);
    problems += 1;
  }
}
if (mode === "--check") {
  for (const file of readdirSync(dir).filter((f) => f.endsWith(".idl")))
    if (!needed.has(file.slice(0, -4))) {
      console.error(`${dir}/${file}: not in the closure of foxglove::SceneUpdate`);
      problems += 1;
    }
}
console.log(`${needed.size} types, ${problems} problems`);
process.exit(problems === 0 ? 0 : 1);
