#!/usr/bin/python3
"""The docs against the code: the README's size and its two commands, every link and
anchor between the docs, every setting rltsc_train accepts named in config/defaults.yaml
and docs/learner.md, and no doc pointing at files a clone does not have."""

import os
import re
import subprocess
import unittest

import rostest
import yaml

from sweep_helpers import ROOT

DOCS = os.path.join(ROOT, "docs")
README = os.path.join(ROOT, "README.md")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def markdown_files():
    found = [README]
    for folder, _, files in os.walk(DOCS):
        found += [os.path.join(folder, name) for name in sorted(files) if name.endswith(".md")]
    return found


def slug(heading):
    """The anchor GitHub makes of a heading: lower case, punctuation dropped, spaces as '-'."""
    text = re.sub(r"[`*_]", lambda m: "_" if m.group(0) == "_" else "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path):
    found, in_code = set(), False
    with open(path) as f:
        for line in f:
            if line.startswith("```"):
                in_code = not in_code
            elif not in_code and line.startswith("#"):
                found.add(slug(line.lstrip("#")))
    return found


def flat_keys(node, prefix=""):
    for key, value in node.items():
        if isinstance(value, dict):
            yield from flat_keys(value, prefix + key + ".")
        else:
            yield prefix + key


def find_train():
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(":"):
        candidate = os.path.join(prefix, "lib", "rltsc_agent", "rltsc_train")
        if prefix and os.access(candidate, os.X_OK):
            return candidate
    return os.path.join(ROOT, "build", "devel", "lib", "rltsc_agent", "rltsc_train")


class DocsTest(unittest.TestCase):
    def test_the_readme_is_a_five_minute_read_that_starts_with_the_two_commands(self):
        with open(README) as f:
            text = f.read()
        self.assertLessEqual(len(text.splitlines()), 200)
        self.assertLessEqual(len(text.split()), 1200)
        first_block = text.split("```")[1]
        commands = [line.split("#")[0].strip() for line in first_block.splitlines()[1:] if line.strip()]
        self.assertEqual(commands, ["./rltsc.sh train", "./rltsc.sh test"])
        for needed in ("## Requirements", "Debian 12", "AVX512-BF16", "training done: evaluation",
                       "N passed, N failed", "## Results", "docs/README.md"):
            self.assertIn(needed, text)

    def test_every_link_and_anchor_resolves(self):
        broken = []
        checked = 0
        for path in markdown_files():
            with open(path) as f:
                text = re.sub(r"```.*?```", "", f.read(), flags=re.S)
            for target in LINK.findall(text):
                if re.match(r"[a-z]+:", target):
                    continue  # http(s), mailto: not reachable from here
                file_part, _, anchor = target.partition("#")
                resolved = os.path.normpath(os.path.join(os.path.dirname(path), file_part)) if file_part else path
                checked += 1
                if not os.path.exists(resolved):
                    broken.append("%s: %s (no such file)" % (os.path.relpath(path, ROOT), target))
                elif anchor and resolved.endswith(".md") and anchor not in anchors(resolved):
                    broken.append("%s: %s (no such heading)" % (os.path.relpath(path, ROOT), target))
        self.assertEqual(broken, [])
        self.assertGreater(checked, 40)

    def test_a_broken_link_would_be_found(self):
        # The checker itself: a heading's slug, and a link to a heading that is not there.
        self.assertEqual(slug(" Python: the `rltsc_env` client"), "python-the-rltsc_env-client")
        self.assertEqual(slug("Long checks (not in CI)"), "long-checks-not-in-ci")
        self.assertNotIn("no-such-heading", anchors(os.path.join(DOCS, "ros.md")))

    def test_every_setting_is_in_the_defaults_and_in_learner_md(self):
        result = subprocess.run([find_train(), "--check"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, timeout=120)
        self.assertEqual(result.returncode, 0, result.stdout)
        accepted = set(flat_keys(yaml.safe_load(result.stdout)))
        self.assertGreater(len(accepted), 45)
        with open(os.path.join(ROOT, "config", "defaults.yaml")) as f:
            defaults = set(flat_keys(yaml.safe_load(f)))
        self.assertEqual(sorted(accepted - defaults), [], "keys rltsc_train takes that defaults.yaml lacks")
        self.assertEqual(sorted(defaults - accepted), [], "keys in defaults.yaml that rltsc_train does not take")
        with open(os.path.join(DOCS, "learner.md")) as f:
            table = set(re.findall(r"^\| `([a-z_.0-9]+)` \|", f.read(), flags=re.M))
        self.assertEqual(sorted(accepted - table), [], "keys missing from docs/learner.md's settings table")
        # Every key of defaults.yaml carries a comment, on its line or on the lines just above it.
        with open(os.path.join(ROOT, "config", "defaults.yaml")) as f:
            lines = f.read().splitlines()
        bare = [line.split(":")[0].strip() for i, line in enumerate(lines)
                if re.match(r"\s*[a-z_]+:\s*\S", line) and "#" not in line and not lines[i - 1].lstrip().startswith("#")]
        self.assertEqual(bare, [], "keys of defaults.yaml without a comment")

    def test_no_doc_points_outside_the_clone(self):
        # A clone has no ../shared; docs name the project's own files.
        offenders = []
        for path in markdown_files() + [os.path.join(ROOT, "config", "defaults.yaml")]:
            with open(path) as f:
                for number, line in enumerate(f, 1):
                    if re.search(r"(^|[\s`(/])shared/(spec|reference|peers)", line):
                        offenders.append("%s:%d" % (os.path.relpath(path, ROOT), number))
        self.assertEqual(offenders, [])


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "docs", DocsTest)
