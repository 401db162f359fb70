// The independent parser: ajv (npm, not ours) checks every message the master sent against the
// official VDA 5050 JSON schemas of the version the message says it is.
// usage: node validate.js SCHEMAS_DIR MESSAGES.json
//   MESSAGES.json: [{"topic": "uagv/v2/M/S/order", "payload": "<the JSON text sent>"}, ...]
// Prints one line per message that breaks its schema (or is not JSON) and exits 1 if any did.
"use strict";
const fs = require("fs");
const path = require("path");
const Ajv2020 = require("ajv/dist/2020");
const addFormats = require("ajv-formats");

const [schemas, file] = process.argv.slice(2);
const ajv = new Ajv2020({ allErrors: true, strict: false }); // strict: the schemas' "subtopic"
addFormats(ajv);
const compiled = new Map();

function validator(version, kind) {
  const key = `${version}/${kind}`;
  if (!compiled.has(key)) {
    const text = fs.readFileSync(path.join(schemas, version, `${kind}.schema`), "utf8");
    compiled.set(key, ajv.compile(JSON.parse(text)));
  }
  return compiled.get(key);
}

let bad = 0;
const messages = JSON.parse(fs.readFileSync(file, "utf8"));
for (const { topic, payload } of messages) {
  const kind = topic.split("/").pop();
  let why = null;
  try {
    const message = JSON.parse(payload);
    const validate = validator(String(message.version), kind);
    if (!validate(message)) {
      why = ajv.errorsText(validate.errors);
    }
  } catch (error) {
    why = error.message;
  }
  if (why !== null) {
    bad += 1;
    console.log(`${topic}: ${why}: ${payload.slice(0, 300)}`);
  }
}
console.log(`${messages.length} messages, ${bad} invalid`);
process.exit(bad ? 1 : 0);
