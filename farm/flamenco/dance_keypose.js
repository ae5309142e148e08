// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco 3 job type: beats and key poses of every take of a manifest (dance_keypose).
//
// Install: copy this file into the `scripts/` folder next to the flamenco-manager executable and
// restart the Manager (farm/README.md). One task per chunk of takes runs
//   {blender} -b --factory-startup --addons <module> --command dance_keypose detect
//       --manifest M --shard K/N --out-dir OUT --skip-existing|--no-skip-existing [--allow-failed-takes]
//       [detect options]
// (shard K of N = ceil(takes / chunk size); every take is in exactly one shard, see
// dance_keypose/cli/manifest.py; inside Blender the takes of a task run one after another, so a
// machine with several cores runs several Flamenco workers), and a last task, depending on all
// of them, runs
//   {blender} -b --factory-startup --addons <module> --command dance_keypose summary merge OUT --manifest M
//       [--allow-failed]
// A take that fails is listed in the summaries and does not fail its task (a failed task would be
// retried and, once failed, keep the merge from running), unless failed_takes_fail_job is set.
// `--factory-startup` keeps the workers' own preferences out of the run, and with them the
// user's enabled add-ons, so `--addons` enables ours explicitly (Blender 4.2+ enables an
// extension given as bl_ext.<repository>.<id> and sets up its bundled wheels).
// A job compiler cannot read files: the number of takes is a setting, counted at submission by
// its `eval` (Python, run by the Flamenco add-on in the submitting Blender).

const JOB_TYPE = {
    label: "Dance Key Poses",
    description: "Beats and key poses of every take of a manifest, in chunks, then one merged summary",
    settings: [
        { key: "manifest", type: "string", subtype: "file_path", required: true, visible: "submission",
          description: "Manifest of takes: one .blend a line, or JSON lines with per-take options " +
                       "(paths relative to the manifest's folder)" },
        { key: "out_dir", type: "string", subtype: "dir_path", required: true, visible: "submission",
          description: "Folder for the results (mirroring the takes' folders), the shards' summaries and " +
                       "dance_keypose_summary.json" },
        { key: "n_takes", type: "int32", required: true, visible: "submission", propargs: { min: 1 },
          eval: "sum(1 for line in open(abspath(settings.manifest), encoding='utf-8-sig') " +
                "if line.strip() and not line.lstrip().startswith('#'))",
          evalInfo: { showLinkButton: true, description: "Count the manifest's takes" },
          description: "Takes in the manifest (sets the number of chunks; every take runs whatever this is)" },
        { key: "chunk_size", type: "int32", default: 20, required: true, visible: "submission",
          propargs: { min: 1 }, description: "Takes per task (one Blender start per task; BENCHMARKS.md has the per-take cost)" },
        { key: "skip_existing", type: "bool", default: true, visible: "submission",
          description: "Keep takes whose results are up to date (a re-run redoes only what failed or changed); " +
                       "off: redo every take" },
        { key: "failed_takes_fail_job", type: "bool", default: false, visible: "submission",
          description: "A take that fails fails its task and the job (else it is listed in the summary " +
                       "and the others go on)" },
        { key: "detect_args", type: "string", default: "", visible: "submission",
          description: "More detect options, as on a command line, e.g. --mode full --figures" },
        { key: "blender", type: "string", default: "{blender}", visible: "web",
          description: "Blender executable on the workers (default: the Manager's {blender} variable)" },
        { key: "addon_module", type: "string", default: "bl_ext.user_default.dance_keypose", visible: "web",
          description: "The extension's module on the workers: bl_ext.<repository>.dance_keypose" },
    ],
};

function compileJob(job) {
    const settings = job.settings;
    const nTakes = positiveInt(settings.n_takes, "n_takes (number of takes)");
    const chunkSize = positiveInt(settings.chunk_size, "chunk_size");
    for (const key of ["manifest", "out_dir", "blender", "addon_module"]) {
        if (!settings[key]) throw `dance_keypose: the setting ${key} is empty`;
    }
    const nShards = Math.ceil(nTakes / chunkSize);
    const extra = splitArgs(settings.detect_args || "");
    print(`dance_keypose: ${nTakes} takes in ${nShards} tasks of about ${chunkSize}`);

    const detectTasks = [];
    for (let k = 1; k <= nShards; k++) {
        const args = ["detect", "--manifest", settings.manifest, "--shard", `${k}/${nShards}`,
                      "--out-dir", settings.out_dir];
        args.push(settings.skip_existing ? "--skip-existing" : "--no-skip-existing");
        if (!settings.failed_takes_fail_job) args.push("--allow-failed-takes");
        const task = author.Task(`detect-${k}-of-${nShards}`, "blender");
        task.addCommand(blenderCommand(settings, args.concat(extra)));
        job.addTask(task);
        detectTasks.push(task);
    }

    const merge = author.Task("merge-summaries", "blender");
    const mergeArgs = ["summary", "merge", settings.out_dir, "--manifest", settings.manifest];
    if (!settings.failed_takes_fail_job) mergeArgs.push("--allow-failed");
    merge.addCommand(blenderCommand(settings, mergeArgs));
    for (const task of detectTasks) merge.addDependency(task);
    job.addTask(merge);
}

// `blender-render` runs {exe} {exeArgs} {argsBefore} {blendfile} {args} without a shell: every
// element of the lists is one argument, so paths with spaces need no quoting. The blend file is
// left empty (the worker then leaves it out): each take names its own file in the manifest.
function blenderCommand(settings, commandArgs) {
    return author.Command("blender-render", {
        exe: settings.blender,
        exeArgs: "",
        argsBefore: ["-b", "--factory-startup", "--addons", settings.addon_module],
        blendfile: "",
        args: ["--command", "dance_keypose"].concat(commandArgs),
    });
}

function positiveInt(value, what) {
    const n = Number(value);
    if (!Number.isInteger(n) || n < 1) throw `dance_keypose: ${what} must be a whole number >= 1, got ${value}`;
    return n;
}

// Split a command line into words: whitespace separates, '...' and "..." group. Backslashes are
// kept as they are (Windows paths), so a quote cannot be escaped: use the other kind of quote.
function splitArgs(text) {
    const args = [];
    let current = null, quote = null;
    for (let i = 0; i < text.length; i++) {
        const c = text[i];
        if (quote === "'") {
            if (c === "'") quote = null; else current += c;
        } else if (quote === '"') {
            if (c === '"') quote = null; else current += c;
        } else if (c === "'" || c === '"') {
            quote = c;
            current = current || "";
        } else if (/\s/.test(c)) {
            if (current !== null) args.push(current);
            current = null;
        } else {
            current = (current || "") + c;
        }
    }
    if (quote) throw `dance_keypose: unbalanced ${quote} in detect_args: ${text}`;
    if (current !== null) args.push(current);
    return args;
}
