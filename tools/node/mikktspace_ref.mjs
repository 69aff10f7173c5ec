// Runs the MikkTSpace reference (npm `mikktspace`, a WASM build of the Rust port of
// mikktspace.c) on an unindexed corner list passed through raw float32 files.
//
// usage: node mikktspace_ref.mjs POSITIONS.f32 NORMALS.f32 UVS.f32 OUT.f32
//   inputs: little-endian float32, 9 / 9 / 6 values per triangle (one entry per corner)
//   output: little-endian float32, 4 values (x, y, z, w) per corner
// Prints one JSON line: {"corners": n, "generate_ms": t} (t = time in generateTangents).
import { readFileSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
// CommonJS entry point: the ES-module build needs a bundler to load its WASM.
const { generateTangents } = require("mikktspace");

function readF32(path) {
  const buf = readFileSync(path);
  return new Float32Array(buf.buffer, buf.byteOffset, buf.byteLength / 4);
}

const [posPath, nrmPath, uvPath, outPath] = process.argv.slice(2);
if (!outPath) {
  console.error("usage: node mikktspace_ref.mjs POSITIONS.f32 NORMALS.f32 UVS.f32 OUT.f32");
  process.exit(2);
}
const positions = readF32(posPath);
const normals = readF32(nrmPath);
const uvs = readF32(uvPath);
const corners = positions.length / 3;
if (normals.length !== 3 * corners || uvs.length !== 2 * corners || corners % 3 !== 0) {
  console.error(`mikktspace_ref: inconsistent array lengths ${positions.length} ${normals.length} ${uvs.length}`);
  process.exit(2);
}
const t0 = process.hrtime.bigint();
const tangents = generateTangents(positions, normals, uvs);
const t1 = process.hrtime.bigint();
writeFileSync(outPath, Buffer.from(tangents.buffer, tangents.byteOffset, tangents.byteLength));
console.log(JSON.stringify({ corners, generate_ms: Number(t1 - t0) / 1e6 }));
