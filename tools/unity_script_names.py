#!/usr/bin/env python3
"""Fails when a MonoBehaviour or ScriptableObject subclass of the Unity package is not alone in a
script file named after it.

Unity binds a script file (its .meta GUID) to the one class whose name is the file's name: any
other MonoBehaviour or ScriptableObject in the file cannot be added to a GameObject, created as
an asset, or kept in a saved scene. Compiling against stubs cannot see this, so this reads the
sources: every class declaration of unity/ (except the folders Unity ignores, ending in '~',
other than Samples~, which users import), its base class, and transitively whether it derives
from MonoBehaviour or ScriptableObject (or Unity's own subclasses of them, e.g. EditorWindow).

    tools/unity_script_names.py              # check unity/
    tools/unity_script_names.py --self-test  # the checker on cases that must pass and fail
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unity")

# Unity's classes that are MonoBehaviours or ScriptableObjects themselves.
UNITY_ROOTS = {
    "MonoBehaviour", "ScriptableObject", "StateMachineBehaviour", "EditorWindow", "Editor",
    "ScriptableWizard", "ScriptableSingleton", "AssetImporter", "ScriptedImporter",
    "UIBehaviour", "NetworkBehaviour", "PlayableAsset", "TrackAsset", "SettingsProvider",
}

DECL = re.compile(
    r"\b(?P<mods>(?:(?:public|internal|private|protected|abstract|sealed|static|partial|unsafe)\s+)*)"
    r"class\s+(?P<name>[A-Za-z_]\w*)\s*(?P<generic><[^>{]*>)?\s*(?::\s*(?P<bases>[^{]*?))?\s*(?:where\b[^{]*)?\{"
)


def strip(src):
    """Removes comments, strings and character literals (keeping line breaks)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * src.count("\n", i, j))
            i = j
        elif src.startswith('@"', i) or src.startswith('$@"', i) or src.startswith('@$"', i):
            j = src.index('"', i) + 1
            while j < n and not (src[j] == '"' and not src.startswith('""', j)):
                j += 2 if src.startswith('""', j) else 1
            out.append('""')
            i = j + 1
        elif c == '"' or c == "'":
            j = i + 1
            while j < n and src[j] != c and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            out.append('""')
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def declarations(src):
    """(name, base or None, is_generic, is_abstract) for every class declared in src."""
    for m in DECL.finditer(strip(src)):
        base = None
        if m.group("bases"):
            first = m.group("bases").split(",")[0].strip()
            first = re.sub(r"<.*", "", first).strip()
            base = first.split(".")[-1] if first else None
        yield m.group("name"), base, bool(m.group("generic")), "abstract" in m.group("mods").split()


def problems(files):
    """files: {path: source}. Returns the list of problems (empty when every script is bound)."""
    decls = {path: list(declarations(src)) for path, src in files.items()}
    base_of = {}
    for path, ds in decls.items():
        for name, base, _, _ in ds:
            base_of.setdefault(name, base)

    def is_unity_object(name, seen=()):
        if name in UNITY_ROOTS:
            return True
        base = base_of.get(name)
        return base is not None and base not in seen and is_unity_object(base, seen + (name,))

    out = []
    for path, ds in sorted(decls.items()):
        stem = os.path.splitext(os.path.basename(path))[0]
        scripts = [(n, g, a) for n, b, g, a in ds if b is not None and is_unity_object(b)]
        for name, generic, abstract in scripts:
            if generic or abstract:
                continue  # never attached or instantiated by Unity itself
            if name != stem:
                out.append("%s: %s derives from MonoBehaviour/ScriptableObject but the file is %s.cs; "
                           "Unity binds a script only to the class named after its file: move it to %s.cs"
                           % (path, name, stem, name))
    return out


def package_files():
    files = {}
    for d, dirs, names in os.walk(ROOT):
        dirs[:] = sorted(x for x in dirs if not x.endswith("~") or x == "Samples~")
        for name in sorted(names):
            if name.endswith(".cs"):
                p = os.path.join(d, name)
                files[os.path.relpath(p, os.path.join(ROOT, ".."))] = open(p, encoding="utf-8").read()
    return files


def self_test():
    mb = "using UnityEngine;\nnamespace N {\n%s\n}\n"
    cases = [
        # (files, expected number of problems, what)
        ({"A/Good.cs": mb % "public class Good : MonoBehaviour { }"}, 0, "one MonoBehaviour named after its file"),
        ({"A/Many.cs": mb % "public class One : MonoBehaviour { }\npublic class Two : MonoBehaviour { }"}, 2,
         "two MonoBehaviours in a file named after neither (the old DragonPathComponents.cs)"),
        ({"A/One.cs": mb % "public class One : MonoBehaviour { }\n[System.Serializable] public class Ev : UnityEngine.Events.UnityEvent<string> { }"}, 0,
         "a MonoBehaviour with a plain serializable class beside it"),
        ({"A/Data.cs": mb % "[CreateAssetMenu] public sealed class Settings : UnityEngine.ScriptableObject { }"}, 1,
         "a ScriptableObject (qualified base) in a file of another name"),
        ({"A/Base.cs": mb % "public class Base : MonoBehaviour { }",
          "A/Wrong.cs": mb % "public class Derived : Base, System.IDisposable { public void Dispose() { } }"}, 1,
         "an indirect MonoBehaviour subclass, base in another file"),
        ({"A/Win.cs": "namespace E { class Other : UnityEditor.EditorWindow { } }"}, 1, "an EditorWindow"),
        ({"A/Gen.cs": mb % "public abstract class Gen<T> : MonoBehaviour { }\npublic abstract class Abs : MonoBehaviour { }"}, 0,
         "generic and abstract bases are never bound"),
        ({"A/Doc.cs": mb % "// public class Fake : MonoBehaviour { }\n/* class Fake2 : MonoBehaviour { } */\n"
          "public class Doc { string s = \"class Fake3 : MonoBehaviour {\"; }"}, 0, "comments and strings are not code"),
        ({"A/Nested.cs": mb % "public class Nested { public class Inner : MonoBehaviour { } }"}, 1,
         "a nested MonoBehaviour cannot be bound either"),
    ]
    bad = 0
    for files, want, what in cases:
        got = problems(files)
        if len(got) != want:
            bad += 1
            print("self-test FAILED: %s: %d problems, expected %d: %s" % (what, len(got), want, got))
    print("unity_script_names self-test: %d of %d cases right" % (len(cases) - bad, len(cases)))
    return 1 if bad else 0


def main():
    if "--self-test" in sys.argv:
        return self_test()
    files = package_files()
    found = problems(files)
    for p in found:
        print(p)
    if not found:
        print("unity_script_names: %d script files, every MonoBehaviour/ScriptableObject in a file of its name" % len(files))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
