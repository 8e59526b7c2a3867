"""The Dockerfile cannot be built here (no engine), so check what can drift: its sources and the
build context, the recipe, what the image keeps, and the user the nodes run as."""

from __future__ import annotations

import os
import posixpath
import re
import shlex

from support.ros_env import REPO

DOCKERFILE = REPO / "docker" / "Dockerfile"


def instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs, continuation lines joined, comments dropped."""
    joined, current = [], ""
    for raw in DOCKERFILE.read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        current = f"{current} {line[:-1]}" if line.endswith("\\") else f"{current} {line}"
        if not line.endswith("\\"):
            joined.append(current.strip())
            current = ""
    return [(text.split(None, 1)[0].upper(), text.split(None, 1)[1]) for text in joined]


def test_every_copy_source_exists():
    sources = []
    for instruction, args in instructions():
        if instruction in ("COPY", "ADD"):
            words = [w for w in shlex.split(args) if not w.startswith("--")]
            sources += words[:-1]
    assert sources, "the Dockerfile copies nothing"
    missing = [s for s in sources if not (REPO / s).exists()]
    assert not missing, f"COPY/ADD sources missing from the repository: {missing}"


def test_run_steps_call_the_setup_entry_point():
    runs = [args for instruction, args in instructions() if instruction == "RUN"]
    assert any("scripts/setup.sh" in run for run in runs)
    assert not any("colcon build" in run or "pip install" in run for run in runs), (
        "the image must not carry a second install recipe"
    )


# ------------------------------------------------------------------ build context (.dockerignore)

DOCKERIGNORE = REPO / ".dockerignore"  # compose.yaml and the README build from the repository root
HEAVY = (  # what the context must not carry: a file inside each
    ".venv/bin/python",
    "ros2_ws/build/rail_abs_sim/setup.py",
    "ros2_ws/install/setup.bash",
    "ros2_ws/log/latest_build/events.log",
    "runs/paper/bag/bag_0.mcap",
    ".git/HEAD",
    ".cache/pip/http/x",
    ".stamps/lock",
    ".pytest_cache/v/cache/nodeids",
    ".mypy_cache/3.11/x.json",
    ".ruff_cache/CACHEDIR.TAG",
    ".hypothesis/examples/x",
    "ros2_ws/src/rail_abs_sim/rail_abs_sim/__pycache__/graph.cpython-311.pyc",
    "ros2_ws/src/rail_abs_sim/rail_abs_sim.egg-info/PKG-INFO",
)
GENERATED = ("__pycache__", ".egg-info", ".pyc")  # byte code and build leftovers, left out


def _pattern_regex(pattern: str) -> re.Pattern[str]:
    """A .dockerignore pattern as Docker's pattern matcher compiles it (moby/patternmatcher):
    `*` and `?` within one path element, `**` across any number of them."""
    out, i = "", 0
    while i < len(pattern):
        ch = pattern[i]
        if pattern.startswith("**", i):
            i += 2
            if pattern.startswith("/", i):
                i += 1
            out += ".*" if i == len(pattern) else "(.*/)?"
            continue
        if ch == "*":
            out += "[^/]*"
        elif ch == "?":
            out += "[^/]"
        elif ch == "[":
            end = pattern.index("]", i)
            out += pattern[i : end + 1]
            i = end
        else:
            out += re.escape(ch)
        i += 1
    return re.compile(f"^{out}$")


def dockerignore() -> list[tuple[bool, re.Pattern[str]]]:
    """(is an exception, pattern) pairs of the root .dockerignore, in order."""
    assert DOCKERIGNORE.is_file(), "no .dockerignore at the build context's root"
    rules = []
    for raw in DOCKERIGNORE.read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        exception = line.startswith("!")
        cleaned = posixpath.normpath(line.removeprefix("!").strip().lstrip("/"))
        rules.append((exception, _pattern_regex(cleaned)))
    return rules


def left_out(path: str, rules: list[tuple[bool, re.Pattern[str]]]) -> bool:
    """Whether Docker leaves path out of the context: as moby's MatchesOrParentMatches, the
    last rule that matches the path or one of its parent folders decides."""
    parts = path.split("/")
    candidates = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    excluded = False
    for exception, regex in rules:
        if exception != excluded:
            continue  # an exclusion of what is out already, or an exception for what is in
        if any(regex.match(candidate) for candidate in candidates):
            excluded = not exception
    return excluded


def copy_steps() -> list[tuple[list[str], list[str]]]:
    """(flags, words) of each COPY/ADD: sources, then the destination."""
    steps = []
    for instruction, args in instructions():
        if instruction in ("COPY", "ADD"):
            words = shlex.split(args)
            steps.append(
                (
                    [w for w in words if w.startswith("--")],
                    [w for w in words if not w.startswith("--")],
                )
            )
    return steps


def copied_files() -> list[str]:
    """Every file of the repository that a COPY/ADD takes, byte code and build leftovers aside."""
    files = []
    for _flags, words in copy_steps():
        for source in words[:-1]:
            path = REPO / source
            found = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
            files += [
                p.relative_to(REPO).as_posix()
                for p in found
                if not any(part.endswith(GENERATED) for part in p.relative_to(REPO).parts)
            ]
    return files


def test_build_context_leaves_out_the_venv_builds_runs_caches_and_git():
    rules = dockerignore()
    carried = [path for path in HEAVY if not left_out(path, rules)]
    assert not carried, f"the build context carries {carried}: add them to .dockerignore"


def test_build_context_keeps_everything_the_dockerfile_copies():
    assert not (REPO / "docker" / "Dockerfile.dockerignore").exists(), (
        "a Dockerfile.dockerignore would replace the root .dockerignore for this Dockerfile"
    )
    rules = dockerignore()
    files = copied_files()
    assert len(files) > 20, files
    missing = [path for path in files if left_out(path, rules)]
    assert not missing, f".dockerignore leaves out what the Dockerfile copies: {missing}"


def test_dockerignore_matching_follows_docker():
    """The matcher above, on the cases that decide: parents, `**`, exceptions, the last rule."""
    rules = [(False, _pattern_regex("*")), (True, _pattern_regex("scripts"))]
    rules.append((False, _pattern_regex("**/__pycache__")))
    assert left_out(".venv/bin/python", rules)
    assert not left_out("scripts/setup.sh", rules)
    assert left_out("scripts/__pycache__/x.pyc", rules)
    assert left_out("__pycache__/x.pyc", rules)
    assert not left_out("scripts", rules)


# ------------------------------------------------------------------ what the image keeps


def env_before(index: int) -> dict[str, str]:
    """The ENV variables set by the instructions before instructions()[index]."""
    env: dict[str, str] = {}
    for instruction, args in instructions()[:index]:
        if instruction != "ENV":
            continue
        words = shlex.split(args)
        if "=" not in words[0]:  # legacy form: ENV KEY value with spaces
            env[words[0]] = args.split(None, 1)[1] if len(words) > 1 else ""
        else:
            env.update(word.split("=", 1) for word in words)
    return env


def test_no_pip_cache_in_the_image():
    """Every pip install of the build, the Dockerfile's and those of the scripts/setup.sh it
    runs, passes --no-cache-dir, or runs with PIP_NO_CACHE_DIR set (which pip honours over the
    PIP_CACHE_DIR that setup.sh sets)."""
    steps = instructions()
    setup_installs = [
        line.strip()
        for line in (REPO / "scripts" / "setup.sh").read_text().splitlines()
        if "pip install" in line and not line.strip().startswith("#")
    ]
    assert setup_installs, "scripts/setup.sh installs nothing with pip: update this test"
    for index, (instruction, args) in enumerate(steps):
        if instruction != "RUN":
            continue
        installs = [args] if "pip install" in args else []
        if "scripts/setup.sh" in args:
            installs += setup_installs
        if not installs:
            continue
        env = env_before(index)
        if env.get("PIP_NO_CACHE_DIR", "").lower() in ("1", "true", "yes", "on"):
            continue
        cached = [line for line in installs if "--no-cache-dir" not in line]
        assert not cached, f"RUN {args}: pip installs with its cache, {cached}"


def test_apt_lists_are_removed_where_they_are_fetched():
    for instruction, args in instructions():
        if instruction == "RUN" and "apt-get" in args:
            assert "rm -rf /var/lib/apt/lists" in args, (
                f"RUN {args}: the apt lists stay in the layer"
            )


def run_commands(args: str) -> list[list[str]]:
    """The simple commands of a RUN, split at && and ;, each as words."""
    return [shlex.split(part) for part in re.split(r"&&|;", args) if part.strip()]


def arg_defaults() -> dict[str, str]:
    defaults = {}
    for instruction, args in instructions():
        if instruction == "ARG" and "=" in args:
            name, value = args.split("=", 1)
            defaults[name.strip()] = value.strip().strip("\"'")
    return defaults


def resolve(word: str) -> str:
    """$NAME or ${NAME} by the ARG defaults."""
    match = re.fullmatch(r"\$\{?(\w+)\}?", word)
    return arg_defaults().get(match.group(1), word) if match else word


def created_user() -> tuple[str, int]:
    """(login, uid) of the user that a RUN creates with useradd."""
    users = []
    for instruction, args in instructions():
        if instruction == "RUN":
            users += [c for c in run_commands(args) if c[0] == "useradd"]
    assert len(users) == 1, f"the Dockerfile creates {len(users)} users with useradd"
    words = users[0]
    uid_flags = [i for i, w in enumerate(words) if w in ("-u", "--uid") or w.startswith("--uid=")]
    assert uid_flags, f"{shlex.join(words)}: no fixed uid (--uid)"
    flag = words[uid_flags[0]]
    uid = resolve(flag.split("=", 1)[1] if "=" in flag else words[uid_flags[0] + 1])
    assert uid.isdigit(), f"uid {uid} is not a fixed number"
    return words[-1], int(uid)


def test_nodes_run_as_a_fixed_user_other_than_root():
    steps = instructions()
    login, uid = created_user()
    assert uid > 0 and login != "root"
    users = [
        (i, args.strip()) for i, (instruction, args) in enumerate(steps) if instruction == "USER"
    ]
    assert users, "no USER: the containers run as root"
    index, user = users[-1]
    assert user.split(":")[0] in (login, str(uid)), f"USER {user} is not the user created, {login}"
    starts = [i for i, (instruction, _) in enumerate(steps) if instruction in ("ENTRYPOINT", "CMD")]
    assert starts and index < min(starts), "USER must come before ENTRYPOINT and CMD"


def test_the_user_owns_the_workspace_and_the_run_folder():
    steps = instructions()
    login, uid = created_user()
    owners = (login, str(uid))
    workdirs = [args.strip() for instruction, args in steps if instruction == "WORKDIR"]
    assert workdirs, "no WORKDIR"
    workdir = workdirs[-1]
    commands = [c for i, a in steps if i == "RUN" for c in run_commands(a)]
    made = {w for c in commands if c[0] == "mkdir" for w in c[1:] if not w.startswith("-")}
    assert f"{workdir}/runs" in made, f"no RUN creates the run folder {workdir}/runs"
    owned, recursive = set(), False
    for command in commands:
        if command[0] != "chown":
            continue
        owner, *targets = [w for w in command[1:] if not w.startswith("-")]
        if owner.split(":")[0] in owners:
            owned.update(targets)
            recursive = recursive or "-R" in command or "--recursive" in command
    assert workdir in owned and (recursive or f"{workdir}/runs" in owned), (
        f"{workdir} and {workdir}/runs are not chowned to {login}"
    )
    # The build runs as the user, so that what setup.sh writes (.venv, the workspace) is theirs,
    # and what is copied into the workspace is theirs too.
    users = [i for i, (instruction, _) in enumerate(steps) if instruction == "USER"]
    assert users, "no USER: the build and the containers run as root"
    user_at = users[-1]
    setup_at = next(i for i, (ins, args) in enumerate(steps) if ins == "RUN" and "setup.sh" in args)
    assert user_at < setup_at, "scripts/setup.sh runs as root: the user would not own the venv"
    for instruction, args in steps:
        if instruction == "COPY":
            words = shlex.split(args)
            if words[-1].startswith("/usr/"):
                continue  # the entrypoint and the healthcheck: root's, read and run by all
            chown = [w for w in words if w.startswith("--chown=")]
            assert chown and chown[0].split("=", 1)[1].split(":")[0] in owners, (
                f"COPY {args}: root owns it in the user's workspace"
            )


def test_installed_scripts_are_executable():
    for _flags, words in copy_steps():
        if words[-1].startswith("/usr/local/bin/"):
            for source in words[:-1]:
                assert os.access(REPO / source, os.X_OK), f"{source} is not executable"
