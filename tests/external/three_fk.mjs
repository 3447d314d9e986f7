// SPDX-License-Identifier: MIT
// Forward kinematics of a BVH file as three.js computes it (BVHLoader + AnimationMixer),
// written in the JSON schema of `mocap bvh fk` so compare_fk.py can diff the two.
//
// Run (three is pinned in tests/external/package.json; `npm ci` there first):
//   node tests/external/three_fk.mjs IN.bvh OUT.json [IN2.bvh OUT2.json ...]
//        [--every K | --max-frames N] [--frames A:B]
// --every K keeps frames 0, K, 2K...; --max-frames N picks K = ceil(frames / N) per file.
// Several IN OUT pairs share one Node start-up.
//
// Why it is done this way:
// - BVHLoader ADDS position channels to the OFFSET (its track value is offset + channel),
//   so compare against `mocap bvh fk --pos-mode add`; "pos_mode" below says so.
// - The clip is played the way an application plays it: an AnimationMixer on the root
//   bone, one action, LoopOnce + clampWhenFinished (LoopRepeat would wrap the last frame
//   back to frame 0). Each frame is sampled at that keyframe's own time as stored in the
//   track (a Float32Array): sampling at i*frameTime in doubles lands a hair beside the
//   key and blends in up to ~1e-4 of the neighbouring frame, which on the CMU T-pose
//   frame 0 -> 1 jump (up to 177 degrees) would be a visible error that is ours, not
//   three's.
// - End Sites: BVHLoader turns each into a Bone named "ENDSITE" placed at its OFFSET, so
//   they are exposed; we name them "<parent>_End" like mocap does. Bones come out in
//   file order (depth first), which is how they are matched to names here.
// - three stores keyframe values as float32: expect ~1e-7 relative noise, far below the
//   1e-4 tolerance.
import { readFileSync, writeFileSync, renameSync } from 'node:fs';
import { resolve, basename } from 'node:path';
import { fileURLToPath } from 'node:url';
import { AnimationMixer, LoopOnce, Vector3, REVISION } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

function usage() {
	process.stderr.write('usage: node three_fk.mjs IN.bvh OUT.json [IN2 OUT2 ...] ' +
		'[--every K | --max-frames N] [--frames A:B]\n');
	process.exit(2);
}

const args = process.argv.slice(2);
const pos = [];
let every = 1;
let maxFrames = 0;
let framesOpt = null;
for (let i = 0; i < args.length; i++) {
	if (args[i] === '--every') every = parseInt(args[++i], 10);
	else if (args[i] === '--max-frames') maxFrames = parseInt(args[++i], 10);
	else if (args[i] === '--frames') framesOpt = args[++i];
	else pos.push(args[i]);
}
if (pos.length === 0 || pos.length % 2 || !(every >= 1) || !(maxFrames >= 0)) usage();

// The loader reports malformed input with console.error and carries on; treat that as
// a failure so a parse problem cannot pass as a numeric disagreement.
const complaints = [];
console.error = (...m) => complaints.push(m.join(' '));
console.warn = (...m) => complaints.push(m.join(' '));

// three does not export its package.json; read it next to the resolved entry point.
const threeEntry = fileURLToPath(import.meta.resolve('three'));
const threeVersion = JSON.parse(readFileSync(resolve(threeEntry, '../../package.json'), 'utf8')).version;

function fail(msg) {
	process.stderr.write(`three_fk: ${msg}\n`);
	process.exit(1);
}

function convert(src, out) {
	complaints.length = 0;
	const text = readFileSync(src, 'latin1');
	const { skeleton, clip } = new BVHLoader().parse(text);
	if (complaints.length) fail(`${src}: BVHLoader: ${complaints.join('; ')}`);

	const bones = skeleton.bones;
	const index = new Map(bones.map((b, i) => [b, i]));
	const joints = bones.map((b) => {
		const p = b.parent && index.has(b.parent) ? index.get(b.parent) : -1;
		const end = b.name === 'ENDSITE' && b.children.length === 0;
		return { name: end ? `${bones[p].name}_End` : b.name, parent: p, end_site: end };
	});

	// Every animated bone has a track with one key per file frame; take the times from one.
	const times = clip.tracks[0].times;
	const nFrames = times.length;
	for (const t of clip.tracks) {
		if (t.times.length !== nFrames) fail(`${src}: track ${t.name} has ${t.times.length} keys, expected ${nFrames}`);
	}
	// Frame time as the file states it (BVHLoader keys frame i at i*frameTime).
	const ftLine = text.split(/[\r\n]+/).find((l) => /^\s*Frame\s+Time:/i.test(l));
	const frameTime = ftLine ? parseFloat(ftLine.trim().split(/\s+/)[2]) : NaN;

	let a = 0;
	let b = nFrames;
	if (framesOpt) {
		const [lo, hi] = framesOpt.split(':');
		if (lo) a = Math.max(0, parseInt(lo, 10));
		if (hi) b = Math.min(nFrames, parseInt(hi, 10));
	}
	const k = maxFrames > 0 ? Math.max(1, Math.ceil(nFrames / maxFrames)) : every;
	const wanted = [];
	for (let i = a; i < b; i += k) wanted.push(i);

	const root = bones[0];
	const mixer = new AnimationMixer(root);
	const action = mixer.clipAction(clip);
	action.setLoop(LoopOnce, 1);
	action.clampWhenFinished = true;
	action.play();

	const v = new Vector3();
	const frames = [];
	for (const i of wanted) {
		// Reaching the end pauses a LoopOnce action; un-pause so every sample really plays.
		action.paused = false;
		action.enabled = true;
		mixer.setTime(times[i]);
		root.updateMatrixWorld(true);
		frames.push(bones.map((bone) => {
			bone.getWorldPosition(v);
			return [v.x, v.y, v.z];
		}));
	}

	const doc = {
		file: src, frame_time: frameTime, n_frames: nFrames, pos_mode: 'add',
		source: `three.js ${threeVersion} (r${REVISION}) BVHLoader + AnimationMixer`,
		frame_indices: wanted, joints, missing: [], frames,
	};
	writeFileSync(out + '.tmp', JSON.stringify(doc));
	renameSync(out + '.tmp', out);
	process.stdout.write(`three_fk: ${basename(src)}: ${wanted.length} frames x ${joints.length} points\n`);
}

for (let i = 0; i < pos.length; i += 2) convert(resolve(pos[i]), pos[i + 1]);
