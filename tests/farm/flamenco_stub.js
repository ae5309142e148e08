// A stand-in for Flamenco Manager's job compiler runtime, to compile a job type under node.
//
//   node flamenco_stub.js JOB_TYPE.js SETTINGS_JSON
//
// Defines what a Flamenco job compiler script sees (`author.Task`, `author.Command`, `print`,
// `path`, the `job` with its settings and `addTask`), fills the settings' defaults from
// JOB_TYPE as the submission does, runs compileJob(job), and prints one JSON object:
// {"job_type": JOB_TYPE, "settings": {...}, "log": [...], "tasks": [{"name", "type",
// "commands": [{"name", "parameters"}], "dependencies": [task names]}]}, or
// {"error": "..."} when compileJob throws (exit status 1).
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
    addCommand(command) { this.commands.push(command); }
    addDependency(task) {
        if (!(task instanceof Task)) throw new Error("addDependency takes a Task");
        this.dependencies.push(task);
    }
}

const author = {
    Task: (name, type) => new Task(name, type),
    Command: (name, parameters) => ({ name, parameters }),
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
vm.runInContext(fs.readFileSync(scriptPath, "utf8"), context, { filename: scriptPath });
const jobType = vm.runInContext("JOB_TYPE", context);

const settings = JSON.parse(settingsJson || "{}");
for (const s of jobType.settings) {
    if (!(s.key in settings) && "default" in s) settings[s.key] = s.default;
}
const job = { name: "test job", settings, addTask: (task) => tasks.push(task) };
let error = null;
try {
    vm.runInContext("compileJob", context)(job);
} catch (e) {
    error = String(e);
}
const out = error !== null ? { error, log } : {
    job_type: jobType, settings, log,
    tasks: tasks.map((t) => ({
        name: t.name, type: t.type, commands: t.commands,
        dependencies: t.dependencies.map((d) => d.name),
    })),
};
process.stdout.write(JSON.stringify(out) + "\n");
process.exit(error !== null ? 1 : 0);
