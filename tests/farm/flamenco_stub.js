// A stand-in for Flamenco Manager's job compiler runtime (3.5-3.9), to compile a job type under node.
//
//   node flamenco_stub.js JOB_TYPE.js SETTINGS_JSON
//
// What the Manager does, as read in its source (internal/manager/job_compilers/):
// - the script is compiled in strict mode (scripts.go: goja.Compile(filename, src, true));
// - `author.Task(name, type)` refuses an empty name or type (both trimmed), `author.Command(name,
//   parameters[, totalStepCount])` records the step count (0 when not given), and extra arguments
//   of these Go functions are ignored (author.go; goja's wrapReflectFunc);
// - `job.settings` is a copy of the settings as submitted: no defaults filled, no `required`
//   checked (job_compilers.go Compile) — the Blender add-on sends every setting, the REST API
//   only what its caller gives;
// - `job.addTask(task)` stores a *copy* of the task as it is at that moment (author.go AddTask:
//   `append(aj.Tasks, *at)`): commands or dependencies added afterwards are lost.
// Prints one JSON object: {"job_type": JOB_TYPE, "settings": {...}, "log": [...], "tasks": [{"name",
// "type", "commands": [{"name", "parameters", "totalStepCount"}], "dependencies": [task names]}]},
// or {"error": "...", "log": [...]} when compileJob throws (exit status 1).
"use strict";
const fs = require("fs");
const nodePath = require("path");
const vm = require("vm");

const [scriptPath, settingsJson] = process.argv.slice(2);
const log = [];
const tasks = [];

class Task {
    constructor(name, type) {
        this.name = name;
        this.type = type;
        this.commands = [];
        this.dependencies = [];
    }
    addCommand(command) {
        if (!(command instanceof Command)) throw new TypeError("addCommand takes an author.Command");
        this.commands.push(command);
    }
    addDependency(task) {
        if (!(task instanceof Task)) throw new TypeError("addDependency takes an author.Task");
        this.dependencies.push(task);
    }
}

class Command {
    constructor(name, parameters, totalStepCount) {
        this.name = name;
        this.parameters = parameters;
        this.totalStepCount = totalStepCount;
    }
}

function required(text, what) {
    const trimmed = String(text === undefined ? "" : text).trim();
    if (!trimmed) throw new Error(`author.Task(name, type): ${what} is required`);
    return trimmed;
}

const author = {
    Task: (name, type) => new Task(required(name, "name"), required(type, "type")),
    Command: (name, parameters, totalStepCount = 0) => {
        if (!Number.isInteger(totalStepCount)) throw new TypeError(`totalStepCount ${totalStepCount} is not an int`);
        return new Command(String(name), parameters, totalStepCount);
    },
};
// Flamenco's `path` helpers work on forward-slash paths.
const path = {
    join: (...parts) => nodePath.posix.join(...parts),
    dirname: (p) => nodePath.posix.dirname(p),
    basename: (p) => nodePath.posix.basename(p),
    stem: (p) => nodePath.posix.parse(p).name,
};
const context = vm.createContext({
    author, path, print: (...args) => log.push(args.map(String).join(" ")),
});
const source = '"use strict";\n' + fs.readFileSync(scriptPath, "utf8");
vm.runInContext(source, context, { filename: scriptPath, lineOffset: -1 });
const jobType = vm.runInContext("JOB_TYPE", context);

const settings = JSON.parse(settingsJson || "{}");
const job = {
    name: "test job", priority: 50, created: new Date(0), metadata: {},
    settings: JSON.parse(JSON.stringify(settings)), // the job's own copy
    addTask: (task) => {
        if (!(task instanceof Task)) throw new TypeError("addTask takes an author.Task");
        tasks.push({
            name: task.name, type: task.type,
            commands: task.commands.map((c) => JSON.parse(JSON.stringify(c))),
            dependencies: task.dependencies.map((d) => d.name),
        });
    },
};
let error = null;
try {
    vm.runInContext("compileJob", context)(job);
} catch (e) {
    error = String(e);
}
const out = error !== null ? { error, log } : { job_type: jobType, settings: job.settings, log, tasks };
process.stdout.write(JSON.stringify(out) + "\n");
process.exit(error !== null ? 1 : 0);
