// Decodes msgpack payloads captured from the Python side and validates each against the
// JSON Schema exported by `shipsim schema`. Uses only npm packages and the schema files:
// no shipsim code. SHIPSIM_SCHEMAS and SHIPSIM_PAYLOADS name the two folders; each payload
// file is <anything>.msgpack and must carry a `schema` field naming its schema.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readdirSync, readFileSync } from "node:fs";
import { join } from "node:path";
import { decode } from "@msgpack/msgpack";
import Ajv2020 from "ajv/dist/2020.js";

const schemaDir = process.env.SHIPSIM_SCHEMAS;
const payloadDir = process.env.SHIPSIM_PAYLOADS;

function loadValidators() {
  const ajv = new Ajv2020({ strict: true, allErrors: true });
  // Raw bytes have no JSON type: the schemas mark them with "x-msgpack": "bin".
  ajv.addKeyword({
    keyword: "x-msgpack",
    schemaType: "string",
    validate: (kind, data) => kind === "bin" && data instanceof Uint8Array,
    errors: false,
  });
  const validators = new Map();
  for (const f of readdirSync(schemaDir).filter((f) => f.endsWith(".schema.json"))) {
    const s = JSON.parse(readFileSync(join(schemaDir, f), "utf8"));
    const v = ajv.compile(s);
    for (const name of s.properties.schema.enum ?? [s.properties.schema.const]) validators.set(name, v);
  }
  return validators;
}

// Typed view of an array field, checked against its dtype and shape.
const DTYPES = { "<f4": Float32Array, "<f8": Float64Array, "|u1": Uint8Array, "<u1": Uint8Array, "<i4": Int32Array, "<u4": Uint32Array };
function view(arr) {
  const T = DTYPES[arr.dtype];
  const n = arr.shape.reduce((a, b) => a * b, 1);
  assert.equal(arr.data.byteLength, n * T.BYTES_PER_ELEMENT, "byte count matches shape");
  const copy = arr.data.slice(); // aligned copy
  return new T(copy.buffer, copy.byteOffset, n);
}

test("schemas and payloads are there", () => {
  assert.ok(schemaDir && payloadDir, "SHIPSIM_SCHEMAS and SHIPSIM_PAYLOADS must be set");
  assert.ok(readdirSync(payloadDir).some((f) => f.endsWith(".msgpack")));
});

test("every captured payload decodes and validates against its schema", () => {
  const validators = loadValidators();
  const seen = new Set();
  for (const f of readdirSync(payloadDir).filter((f) => f.endsWith(".msgpack"))) {
    const msg = decode(readFileSync(join(payloadDir, f)));
    const validate = validators.get(msg.schema);
    assert.ok(validate, `${f}: no schema for ${msg.schema}`);
    assert.ok(validate(msg), `${f}: ${JSON.stringify(validate.errors)}`);
    seen.add(msg.schema);
  }
  assert.equal(new Set([...seen].map((n) => validators.get(n))).size, new Set(validators.values()).size,
    "a payload of every message type was checked");
});

test("array fields read back as typed arrays with the expected values", () => {
  const msg = decode(readFileSync(join(payloadDir, "LidarScan.msgpack")));
  const ranges = view(msg.ranges);
  const expected = JSON.parse(readFileSync(join(payloadDir, "LidarScan.expected.json"), "utf8"));
  assert.equal(ranges.length, expected.ranges.length);
  expected.ranges.forEach((r, i) => assert.equal(ranges[i], r === null ? Infinity : r));
});

test("a payload that breaks its schema is caught", () => {
  const validators = loadValidators();
  const msg = decode(readFileSync(join(payloadDir, "VesselState.msgpack")));
  msg.x = "north"; // a string where a number belongs
  assert.equal(validators.get(msg.schema)(msg), false);
  const scan = decode(readFileSync(join(payloadDir, "LidarScan.msgpack")));
  scan.ranges.data = Array.from(scan.ranges.data); // a list instead of raw bytes
  assert.equal(validators.get(scan.schema)(scan), false);
});
