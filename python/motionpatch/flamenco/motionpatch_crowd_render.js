// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco 3 job type: render a baked MotionPatch crowd shot in frame chunks.
//
// Install: copy this file into the `scripts` folder beside the Flamenco
// Manager executable (create it if missing) and restart the Manager; the job
// type "MotionPatch Crowd Render" then appears in the Flamenco add-on's
// submission panel. It renders exactly what `motionpatch farm-job` describes
// for Open Job Description: per chunk of frames one task running
//     blender --background --factory-startup SHOT.blend
//             --render-output OUT/frame_#### --render-frame A..B
// --factory-startup: the baked .blend renders without the MotionPatch add-on
// or any user preference, so every worker renders the same pixels.
// (docs/export.md; not run in this repository's tests: there is no Manager here.)

const JOB_TYPE = {
    label: "MotionPatch Crowd Render",
    description: "Render a baked MotionPatch crowd shot in frame chunks (no add-on needed on the workers)",
    settings: [
        {
            key: "frames", type: "string", required: true,
            eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
            evalInfo: { showLinkButton: true, description: "Scene frame range" },
            description: "Frames to render, e.g. '1-300' or '1-10, 20-30'",
        },
        {
            key: "chunk_size", type: "int32", default: 25, visible: "submission",
            description: "Frames per render task",
        },
        {
            key: "render_output_root", type: "string", subtype: "dir_path", required: true, visible: "submission",
            description: "Folder the frames are written to (as frame_####)",
        },
        {
            key: "blendfile", type: "string", required: true, visible: "web",
            description: "The baked shot (filled in by the submission)",
        },
    ],
};

function compileJob(job) {
    print("MotionPatch crowd render job:", job.name);
    const settings = job.settings;
    if (!settings.blendfile) {
        throw "no blend file: save the baked shot and submit it from Blender";
    }
    const output = path.join(settings.render_output_root, "frame_####");
    for (const chunk of frameChunker(settings.frames, settings.chunk_size)) {
        const task = author.Task(`render-${chunk}`, "blender");
        task.addCommand(author.Command("blender-render", {
            exe: "{blender}",
            exeArgs: "{blenderArgs}",
            argsBefore: ["--factory-startup"],
            blendfile: settings.blendfile,
            args: ["--render-output", output, "--render-frame", blenderFrames(chunk)],
        }));
        job.addTask(task);
    }
}

// Flamenco chunks look like "1-25" or "1,3,5"; Blender's --render-frame writes ranges as "1..25".
function blenderFrames(chunk) {
    return chunk.split(",").map((part) => part.trim().replace("-", "..")).join(",");
}
