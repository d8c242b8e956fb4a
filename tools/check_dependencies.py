#!/usr/bin/python3
"""Checks that rltsc.sh's apt list and the package.xml files agree.

    tools/check_dependencies.py [--junit FILE]

Every dependency key of every package.xml must be in
tools/debian_packages.yaml, each of its Debian packages in rltsc.sh's
PACKAGES; every entry of PACKAGES must be asked for by some key or be listed
as tooling. Prints each disagreement; exit 1 if there is one. With --junit,
also writes the result as one JUnit test case.
"""

import argparse
import glob
import os
import re
import sys
import xml.etree.ElementTree as ElementTree
from xml.sax.saxutils import quoteattr

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEPEND_TAGS = ("depend", "build_depend", "build_export_depend", "exec_depend", "test_depend",
               "buildtool_depend", "doc_depend")


def package_keys():
    """{key: [package names asking for it]} over the workspace's packages."""
    manifests = sorted(glob.glob(os.path.join(ROOT, "*", "package.xml")))
    ours = {ElementTree.parse(m).getroot().findtext("name") for m in manifests}
    keys = {}
    for manifest in manifests:
        root = ElementTree.parse(manifest).getroot()
        for tag in DEPEND_TAGS:
            for element in root.findall(tag):
                if element.text not in ours:
                    keys.setdefault(element.text.strip(), []).append(root.findtext("name"))
    return keys


def apt_packages():
    text = open(os.path.join(ROOT, "rltsc.sh")).read()
    match = re.search(r"^PACKAGES=\((.*?)^\)", text, re.S | re.M)
    if not match:
        sys.exit("check_dependencies: no PACKAGES=( ... ) in rltsc.sh")
    return set(re.sub(r"#.*", "", match.group(1)).split())


def problems():
    table = yaml.safe_load(open(os.path.join(ROOT, "tools", "debian_packages.yaml")))
    mapping, tooling = table["keys"], table["tooling"]
    keys, apt = package_keys(), apt_packages()
    found, wanted = [], set()
    for key, users in sorted(keys.items()):
        if key not in mapping:
            found.append("%s (used by %s) has no Debian packages in tools/debian_packages.yaml" %
                         (key, ", ".join(users)))
            continue
        for debian in mapping[key]:
            wanted.add(debian)
            if debian not in apt:
                found.append("%s (for %s, used by %s) is not in rltsc.sh's PACKAGES" % (debian, key, ", ".join(users)))
    for debian in sorted(apt - wanted - set(tooling)):
        found.append("rltsc.sh installs %s, which no package.xml asks for (declare it, or list it as tooling)" %
                     debian)
    for key in sorted(set(mapping) - set(keys)):
        found.append("tools/debian_packages.yaml maps %s, which no package.xml uses" % key)
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--junit")
    args = parser.parse_args()
    found = problems()
    for problem in found:
        print("dependencies: " + problem)
    if args.junit:
        os.makedirs(os.path.dirname(args.junit), exist_ok=True)
        with open(args.junit, "w") as out:
            out.write('<?xml version="1.0" encoding="UTF-8"?>\n<testsuite name="dependencies" tests="1" '
                      'failures="%d">\n  <testcase classname="dependencies" name="package_xml_vs_rltsc_sh">\n'
                      % (1 if found else 0))
            if found:
                out.write("    <failure message=%s/>\n" % quoteattr("; ".join(found)))
            out.write("  </testcase>\n</testsuite>\n")
    if not found:
        print("dependencies: the package.xml files and rltsc.sh's PACKAGES agree")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
