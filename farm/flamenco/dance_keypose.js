// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco 3 job type: beats and key poses of every take of a manifest (dance_keypose).
// Written and tested for Flamenco 3.5-3.9 (farm/README.md says what older Managers lack).
//
// Install: copy this file into the `scripts/` folder next to the flamenco-manager executable
// (farm/README.md). One task per chunk of takes runs, through Flamenco's `blender-render` command,
//   {blender} {blenderArgs} -b --factory-startup --addons <module> --command dance_keypose detect
//       --manifest M --shard K/N --out-dir OUT --skip-existing|--no-skip-existing [--allow-failed-takes]
//       --progress-lines [--figures] [--beats FILE] [detect options]
// (shard K of N = ceil(takes / chunk size); every take is in exactly one shard, see
// dance_keypose/cli/manifest.py; inside Blender the takes of a task run one after another, so a
// machine with several cores runs several Flamenco workers), and a last task, depending on all
// of them, runs
//   {blender} {blenderArgs} -b --factory-startup --addons <module> --command dance_keypose summary merge OUT
//       --manifest M [--allow-failed]
// A take that fails is listed in the summaries and does not fail its task (a failed task would be
// retried and, once failed, keep the merge from running), unless failed_takes_fail_job is set.
// `--factory-startup` keeps the workers' own preferences out of the run, and with them the
// user's enabled add-ons, so `--addons` enables ours explicitly (Blender 4.2+ enables an
// extension given as bl_ext.<repository>.<id> and sets up its bundled wheels).
// A job compiler cannot read files: the number of takes is a setting, counted at submission by
// its `eval` (Python, run by the Flamenco add-on in the submitting Blender).
//
// The Manager copies a job's settings as they were sent and fills no defaults (a job sent through
// the REST API may lack any of them): compileJob falls back on JOB_TYPE's defaults itself and
// checks every value. Paths are mapped between platforms only where a setting's whole value is a
// path (two-way variables), so detect_args may hold no path: the beats file has its own setting.

const JOB_TYPE = {
    label: "Dance Key Poses",
    description: "Beats and key poses of every take of a manifest, in chunks, then one merged summary",
    settings: [
        { key: "manifest", label: "Manifest", type: "string", subtype: "file_path", required: true,
          visible: "submission",
          description: "Manifest of takes on the shared storage: one .blend a line, or JSON lines with per-take " +
                       "options (paths relative to the manifest's folder)" },
        { key: "out_dir", label: "Results Folder", type: "string", subtype: "dir_path", required: true,
          visible: "submission",
          description: "Folder on the shared storage for the results (mirroring the takes' folders), the " +
                       "shards' summaries and dance_keypose_summary.json" },
        { key: "n_takes", label: "Takes", type: "int32", required: true, visible: "submission",
          propargs: { min: 0 },
          eval: "(sum(1 for line in abspath(settings.manifest).read_text(encoding='utf-8-sig').splitlines() " +
                "if line.strip() and not line.lstrip().startswith('#')) " +
                "if settings.manifest and abspath(settings.manifest).is_file() else 0)",
          evalInfo: { showLinkButton: true, description: "Count the manifest's takes" },
          description: "Takes in the manifest (sets the number of tasks; every take runs whatever this is)" },
        { key: "chunk_size", label: "Takes per Task", type: "int32", default: 20, visible: "submission",
          propargs: { min: 1 },
          description: "Takes per task (one Blender start per task; BENCHMARKS.md has the per-take cost)" },
        { key: "skip_existing", label: "Keep Up-to-date Takes", type: "bool", default: true, visible: "submission",
          description: "Keep takes whose results are up to date (a re-run redoes only what failed or changed); " +
                       "off: redo every take" },
        { key: "failed_takes_fail_job", label: "Failed Takes Fail Job", type: "bool", default: false,
          visible: "submission",
          description: "A take that fails fails its task and the job (else it is listed in the summary " +
                       "and the others go on)" },
        { key: "figures", label: "Figures", type: "bool", default: false, visible: "submission",
          description: "Draw each take's figure beside its result; the latest is the job's preview. Needs " +
                       "matplotlib in the workers' Blender (the extension does not bundle it)" },
        { key: "beats_file", label: "Beats File", type: "string", subtype: "file_path", default: "",
          visible: "submission",
          description: "Optional: one file of beat times for every take (takes danced to the same music), " +
                       "as detect --beats FILE; empty: each take's own music" },
        { key: "detect_args", label: "More Detect Options", type: "string", default: "", visible: "submission",
          description: "More detect options, as on a command line, e.g. --mode moves --tempo-hint 120 " +
                       "(no paths: they are not mapped between platforms)" },
        { key: "blender", label: "Blender", type: "string", default: "{blender}", visible: "submission",
          description: "Blender executable on the workers: the Manager's {blender} variable (one path per " +
                       "platform), or another variable of the Manager's" },
        { key: "addon_module", label: "Add-on Module", type: "string", default: "bl_ext.user_default.dance_keypose",
          visible: "submission",
          description: "The extension's module on the workers: bl_ext.<repository>.dance_keypose " +
                       "(user_default: installed per worker; system: a shared system repository), " +
                       "or a Manager variable such as {dance_keypose_module}" },
    ],
};

// Options the job sets itself, or that name one take's files (they go on the manifest's lines).
const NOT_IN_DETECT_ARGS = {
    "--manifest": "the Manifest setting", "--shard": "the job (one shard per task)",
    "--out-dir": "the Results Folder setting", "--skip-existing": "the Keep Up-to-date Takes setting",
    "--no-skip-existing": "the Keep Up-to-date Takes setting",
    "--allow-failed-takes": "the Failed Takes Fail Job setting", "--progress-lines": "the job",
    "--figure": "the Figures setting", "--bvh": "the manifest's lines", "--audio": "the manifest's lines",
    "--audio-offset": "the manifest's lines", "--bvh-scale": "the manifest's lines",
    "--truth": "the manifest's lines", "--output": "the job (results mirror the manifest under Results Folder)",
    "--report": "the job (results mirror the manifest under Results Folder)",
};

function compileJob(job) {
    const s = jobSettings(job.settings || {});
    const nShards = Math.ceil(s.nTakes / s.chunkSize);
    const takesPerTask = Math.ceil(s.nTakes / nShards); // a shard's size is this or one less
    print(`dance_keypose: ${s.nTakes} takes in ${nShards} tasks of at most ${takesPerTask}`);

    const detectTasks = [];
    for (let k = 1; k <= nShards; k++) {
        const args = ["detect", "--manifest", s.manifest, "--shard", `${k}/${nShards}`, "--out-dir", s.outDir,
                      s.skipExisting ? "--skip-existing" : "--no-skip-existing", "--progress-lines"];
        if (!s.failedTakesFailJob) args.push("--allow-failed-takes");
        if (s.figures) args.push("--figures");
        if (s.beatsFile) args.push("--beats", s.beatsFile);
        const task = author.Task(`detect-${k}-of-${nShards}`, "blender");
        task.addCommand(blenderCommand(s, args.concat(s.extra), takesPerTask));
        job.addTask(task); // the Manager stores a copy: the task is complete before this
        detectTasks.push(task);
    }

    const merge = author.Task("merge-summaries", "blender");
    const mergeArgs = ["summary", "merge", s.outDir, "--manifest", s.manifest];
    if (!s.failedTakesFailJob) mergeArgs.push("--allow-failed");
    merge.addCommand(blenderCommand(s, mergeArgs, 0));
    for (const task of detectTasks) merge.addDependency(task);
    job.addTask(merge);
}

// The settings as sent, each checked, with JOB_TYPE's default where one is missing.
function jobSettings(settings) {
    const value = (key) => (settings[key] === undefined || settings[key] === null) ? defaultOf(key) : settings[key];
    if (settings.n_takes === undefined || settings.n_takes === null) {
        throw "dance_keypose: the setting n_takes (Takes) is missing: count the manifest's takes (its lines " +
              "that are neither blank nor # comments), or use the link button of Takes in Blender";
    }
    const s = {
        manifest: farmPath(settings.manifest, "manifest"),
        outDir: farmPath(settings.out_dir, "out_dir"),
        nTakes: positiveInt(settings.n_takes, "n_takes",
                            "the manifest has no takes, or the submitting Blender could not read it"),
        chunkSize: positiveInt(value("chunk_size"), "chunk_size", "give the number of takes per task"),
        skipExisting: bool(value("skip_existing"), "skip_existing"),
        failedTakesFailJob: bool(value("failed_takes_fail_job"), "failed_takes_fail_job"),
        figures: bool(value("figures"), "figures"),
        beatsFile: value("beats_file") === "" ? "" : farmPath(value("beats_file"), "beats_file"),
        extra: detectArgs(text(value("detect_args"), "detect_args")),
        blender: text(value("blender"), "blender") || defaultOf("blender"),
        addonModule: addonModule(text(value("addon_module"), "addon_module") || defaultOf("addon_module")),
    };
    if (s.beatsFile && s.extra.some((word) => word === "--beats" || word.startsWith("--beats="))) {
        throw `dance_keypose: --beats in detect_args and ${named("beats_file")} contradict each other: keep one`;
    }
    return s;
}

// `blender-render` runs {exe} {exeArgs} {argsBefore} {blendfile} {args} without a shell: every
// element of the lists is one argument, so paths with spaces need no quoting. exeArgs keeps the
// farm's {blenderArgs} (Flamenco's default: -b -y; takes are opened without running their scripts
// whatever it says). `blendfile` holds a real argument, --factory-startup: each take names its own
// file in the manifest, and an empty blendfile is refused by workers before 3.5. The step count
// (Flamenco 3.8+) is the takes of the task: detect --progress-lines prints one `Time:` line per take.
function blenderCommand(s, commandArgs, steps) {
    return author.Command("blender-render", {
        exe: s.blender,
        exeArgs: "{blenderArgs}",
        argsBefore: ["-b"],
        blendfile: "--factory-startup",
        args: ["--addons", s.addonModule, "--command", "dance_keypose"].concat(commandArgs),
    }, steps);
}

function defaultOf(key) {
    return JOB_TYPE.settings.find((setting) => setting.key === key).default;
}

function named(key) {
    return `${key} (${JOB_TYPE.settings.find((setting) => setting.key === key).label})`;
}

function text(value, key) {
    if (typeof value !== "string") throw `dance_keypose: the setting ${named(key)} must be text, got ${value}`;
    return value;
}

function bool(value, key) {
    if (typeof value !== "boolean") {
        throw `dance_keypose: the setting ${named(key)} must be true or false, got ${value}`;
    }
    return value;
}

function positiveInt(value, key, advice) {
    if (typeof value !== "number" || !Number.isInteger(value) || value < 1) {
        throw `dance_keypose: the setting ${named(key)} must be a whole number >= 1, got ${value}: ${advice}`;
    }
    return value;
}

// An absolute path of the shared storage as the Manager stores it: POSIX, Windows (drive or UNC),
// or starting with a two-way variable ({storage}/...), which each worker expands to its own path.
function farmPath(value, key) {
    const path = text(value === undefined || value === null ? "" : value, key);
    if (!path.trim()) throw `dance_keypose: the setting ${named(key)} is empty`;
    if (path.startsWith("//")) {
        throw `dance_keypose: ${named(key)} ${path} is relative to the submitting .blend file (//), which the ` +
              "workers do not see: give the absolute path on the shared storage (UNC paths with backslashes)";
    }
    if (!isAbsolute(path)) {
        throw `dance_keypose: ${named(key)} ${path} is not an absolute path: give the path on the shared storage`;
    }
    return path;
}

function isAbsolute(path) {
    return /^(\/|\\\\|[A-Za-z]:[\\/]|\{[^{}\s]+\})/.test(path);
}

function addonModule(module) {
    if (/^(bl_ext\.[A-Za-z0-9_]+\.dance_keypose|\{[^{}\s]+\})$/.test(module)) return module;
    throw `dance_keypose: ${named("addon_module")} is ${module}: give bl_ext.<repository>.dance_keypose ` +
          "(bl_ext.user_default.dance_keypose installed per worker, bl_ext.system.dance_keypose from a shared " +
          "system repository) or a Manager variable such as {dance_keypose_module}";
}

// detect_args split into words, refusing paths and the options the job or the manifest owns.
function detectArgs(line) {
    const words = splitArgs(line);
    words.forEach((word, i) => {
        const at = word.startsWith("--") ? word.indexOf("=") : -1;
        const name = at > 0 ? word.slice(0, at) : word;
        const owned = Object.keys(NOT_IN_DETECT_ARGS).find(
            (option) => option === name || (name.length > 3 && name.startsWith("--") && option.startsWith(name)));
        if (owned) throw `dance_keypose: ${owned} cannot go in detect_args: it is set by ${NOT_IN_DETECT_ARGS[owned]}`;
        const source = name === "--beats" ? (at > 0 ? word.slice(at + 1) : words[i + 1] || "") : "audio";
        if (source !== "audio" && source !== "markers") {
            throw `dance_keypose: --beats ${source} in detect_args: a beats file goes in the Beats File setting ` +
                  "(its path is mapped between platforms)";
        }
        for (const part of at > 0 ? [name, word.slice(at + 1)] : [word]) {
            if (part.startsWith("//") || isAbsolute(part)) {
                throw `dance_keypose: detect_args holds a path (${part}), which is not mapped between platforms: ` +
                      "one beats file for every take goes in the Beats File setting, a take's own files on its " +
                      "manifest line (relative to the manifest)";
            }
        }
    });
    return words;
}

// Split a command line into words: whitespace separates, '...' and "..." group. Backslashes are
// kept as they are (Windows paths), so a quote cannot be escaped: use the other kind of quote.
function splitArgs(line) {
    const args = [];
    let current = null, quote = null;
    for (let i = 0; i < line.length; i++) {
        const c = line[i];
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
    if (quote) throw `dance_keypose: unbalanced ${quote} in detect_args: ${line}`;
    if (current !== null) args.push(current);
    return args;
}
