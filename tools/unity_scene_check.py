#!/usr/bin/env python3
"""Checks the Unity sample scenes (unity/Samples~/**/*.unity) without Unity, for what would make
them load wrong or not work: every object id unique and every local reference resolving; the
scene settings at most once each; each GameObject's component list exactly the components that
name it, its Transform first; the hierarchy consistent (parents and children agree, root orders
0..n-1); each MonoBehaviour's script one of the package's runtime MonoBehaviours (by the GUID
in its .meta), every serialized field one that class declares (public or [SerializeField], not
static, const, readonly or an event), a list where the field is an array, numbers and flags where
it is one, and a reference field pointing at a component of the field's type; built-in meshes
and materials; labels and story actions the built-in ones; one active, enabled camera tagged
MainCamera (Camera.main); and the scene's file name the one the bake window writes, so Bake
Scene then Play works. It does not know every native field Unity writes: a field left out takes
Unity's default.

    tools/unity_scene_check.py               check every sample scene
    tools/unity_scene_check.py --self-test   also check that broken copies are refused
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
PKG = ROOT / "unity"
CLASS_OF_TAG = {1: "GameObject", 4: "Transform", 20: "Camera", 23: "MeshRenderer", 29: "OcclusionCullingSettings",
                33: "MeshFilter", 81: "AudioListener", 104: "RenderSettings", 108: "Light", 114: "MonoBehaviour",
                157: "LightmapSettings", 196: "NavMeshSettings"}
SETTINGS = {"OcclusionCullingSettings", "RenderSettings", "LightmapSettings", "NavMeshSettings"}
# Unity's built-in materials (guid 0000000000000000f000000000000000) by file id.
BUILTIN_MATERIALS = {10303: "Default-Material", 10304: "Default-Skybox"}
BUILTIN_LABELS = {"ground", "grass", "water", "tree", "building", "road", "rock"}
DEFAULT_ACTIONS = {"drink", "eat", "sit", "sleep", "swim"}
# Unity's built-in meshes (guid 0000000000000000e000000000000000) by file id.
BUILTIN_MESHES = {10202: "Cube", 10206: "Cylinder", 10207: "Sphere", 10208: "Capsule", 10209: "Plane", 10210: "Quad"}


def scripts():
    """Script GUID → (class name, source text) for the package's runtime MonoBehaviours (a
    class of the file's name deriving from MonoBehaviour)."""
    out = {}
    for meta in (PKG / "Runtime").rglob("*.cs.meta"):
        m = re.search(r"^guid: ([0-9a-f]{32})$", meta.read_text(), re.M)
        cs = meta.with_suffix("")
        text = cs.read_text()
        if m and re.search(r"\bclass\s+" + re.escape(cs.stem) + r"\s*:\s*MonoBehaviour\b", text):
            out[m.group(1)] = (cs.stem, text)
    return out


def parse(text):
    """Documents as {id: (tag, class, {key: raw value})}, keys at indent 2 (a list's items joined)."""
    lines = text.splitlines()
    errors = []
    if lines[:2] != ["%YAML 1.1", "%TAG !u! tag:unity3d.com,2011:"]:
        errors.append("not a Unity YAML file (header)")
    docs = {}
    cur = None
    key = None
    for n, line in enumerate(lines[2:], 3):
        m = re.match(r"^--- !u!(\d+) &(\d+)$", line)
        if m:
            fid = int(m.group(2))
            if fid in docs:
                errors.append(f"line {n}: object id {fid} used twice")
            cur = docs.setdefault(fid, [int(m.group(1)), None, {}])
            continue
        if cur is None:
            errors.append(f"line {n}: outside any object")
            continue
        if cur[1] is None:
            m = re.match(r"^(\w+):$", line)
            if not m:
                errors.append(f"line {n}: expected the object's class")
            else:
                cur[1] = m.group(1)
            continue
        m = re.match(r"^  ([A-Za-z_][\w ]*): ?(.*)$", line)
        if m:
            key = m.group(1)
            cur[2][key] = m.group(2)
        elif line.startswith("  - ") and key is not None:
            # A list item, marked so a list of one is told from a scalar.
            cur[2][key] += "\n- " + line[4:]
        elif line.startswith("    ") and key is not None:
            cur[2][key] += "\n" + line.strip()
        else:
            errors.append(f"line {n}: unexpected {line!r}")
    return docs, errors


def refs(value):
    return [int(x) for x in re.findall(r"\{fileID: (-?\d+)\}", value)]


def field_type(source, name):
    """The type of serialized field `name`: public or [SerializeField], not static, const,
    readonly or an event (Unity serializes none of those)."""
    decl = r"([\w<>\[\],.]+(?:\s*\[\])?)\s+(?:\w+\s*(?:=[^,;]*)?,\s*)*" + re.escape(name) + r"\s*(?:=|;|,)"
    for m in re.finditer(r"(public|\[SerializeField\][^;{}]*?)\s+((?:\w+\s+)*?)" + decl, source):
        if set(m.group(2).split()) & {"static", "const", "readonly", "event"}:
            continue
        return m.group(3).strip()
    return None


def value_fits(t, v):
    """Whether a serialized value has the shape Unity reads into a field of type `t`."""
    if t.endswith("[]"):
        return v == "[]" or v.startswith("\n- ")
    if v.startswith("\n- "):
        return False
    if t == "float":
        return re.fullmatch(r"-?\d+(\.\d+)?(e-?\d+)?", v) is not None
    if t in ("int", "uint"):
        return re.fullmatch(r"-?\d+", v) is not None
    if t == "bool":
        return v in ("0", "1")
    return True


def check(path, text, known):
    docs, errors = parse(text)
    bake_default = re.search(r'_fileName = "([^"]+)"', (PKG / "Editor/DragonPathBakeWindow.cs").read_text()).group(1)
    owner = {}
    for fid, (tag, cls, fields) in docs.items():
        if CLASS_OF_TAG.get(tag) != cls:
            errors.append(f"object {fid}: tag {tag} is not class {cls}")
        if cls in SETTINGS:
            if [d[1] for d in docs.values()].count(cls) > 1:
                errors.append(f"object {fid}: a second {cls}")
            continue
        for k, v in fields.items():
            for r in refs(v):
                if r != 0 and r not in docs:
                    errors.append(f"object {fid} ({cls}).{k} refers to {r}, which is not in the scene")
        if cls != "GameObject":
            go = refs(fields.get("m_GameObject", ""))
            if len(go) != 1 or go[0] not in docs or docs[go[0]][1] != "GameObject":
                errors.append(f"object {fid} ({cls}) belongs to no GameObject")
            else:
                owner.setdefault(go[0], set()).add(fid)
    main_cameras = 0
    for fid, (tag, cls, fields) in docs.items():
        if cls != "GameObject":
            continue
        listed = set(refs(fields.get("m_Component", "")))
        if listed != owner.get(fid, set()):
            errors.append(f"GameObject {fields.get('m_Name')}: lists {sorted(listed)}, owns {sorted(owner.get(fid, set()))}")
        kinds = [docs[c][1] for c in owner.get(fid, set())]
        if kinds.count("Transform") != 1:
            errors.append(f"GameObject {fields.get('m_Name')}: {kinds.count('Transform')} Transforms")
        first = refs(fields.get("m_Component", ""))[:1]
        if first and docs.get(first[0], [0, None])[1] != "Transform":
            errors.append(f"GameObject {fields.get('m_Name')}: its first component is not its Transform")
        cams = [c for c in owner.get(fid, set()) if docs[c][1] == "Camera"]
        if cams and fields.get("m_TagString") == "MainCamera":
            if fields.get("m_IsActive") != "1" or docs[cams[0]][2].get("m_Enabled") != "1":
                errors.append(f"GameObject {fields.get('m_Name')}: the MainCamera is inactive or disabled (Camera.main skips it)")
            else:
                main_cameras += 1
    roots = []
    for fid, (tag, cls, fields) in docs.items():
        if cls != "Transform":
            continue
        father = refs(fields.get("m_Father", ""))
        if not father or father[0] == 0:
            roots.append(int(fields.get("m_RootOrder", "-1")))
        elif fid not in refs(docs.get(father[0], [0, "", {}])[2].get("m_Children", "")):
            errors.append(f"Transform {fid}: its father {father[0]} does not list it as a child")
        for child in refs(fields.get("m_Children", "")):
            if refs(docs.get(child, [0, "", {}])[2].get("m_Father", "")) != [fid]:
                errors.append(f"Transform {fid}: child {child} names another father")
    if sorted(roots) != list(range(len(roots))):
        errors.append(f"root orders {sorted(roots)} are not 0..{len(roots) - 1}")
    if main_cameras != 1:
        errors.append(f"{main_cameras} cameras tagged MainCamera (the director follows Camera.main)")
    for fid, (tag, cls, fields) in docs.items():
        if cls == "MeshFilter":
            m = re.match(r"\{fileID: (\d+), guid: 0000000000000000e000000000000000, type: 0\}", fields.get("m_Mesh", ""))
            if not m or int(m.group(1)) not in BUILTIN_MESHES:
                errors.append(f"MeshFilter {fid}: not a built-in mesh ({fields.get('m_Mesh')})")
        if cls == "MeshRenderer":
            mats = re.findall(r"\{fileID: (\d+), guid: ([0-9a-f]{32}), type: \d\}", fields.get("m_Materials", ""))
            if not mats or any(g != "0000000000000000f000000000000000" or int(f) not in BUILTIN_MATERIALS for f, g in mats):
                errors.append(f"MeshRenderer {fid}: materials {fields.get('m_Materials')!r} are not built in")
        if cls != "MonoBehaviour":
            continue
        m = re.match(r"\{fileID: 11500000, guid: ([0-9a-f]{32}), type: 3\}", fields.get("m_Script", ""))
        if not m or m.group(1) not in known:
            errors.append(f"MonoBehaviour {fid}: script {fields.get('m_Script')} is none of the package's")
            continue
        name, source = known[m.group(1)]
        own = [k for k in fields if not k.startswith("m_")]
        for k in own:
            t = field_type(source, k)
            if t is None:
                errors.append(f"{name} {fid}: field {k} is not a serialized field of {name}")
                continue
            if not value_fits(t, fields[k]):
                errors.append(f"{name} {fid}: {k} ({t}) holds {fields[k]!r}")
            r = refs(fields[k])
            if r and r[0] != 0:
                target = docs.get(r[0])
                tscript = None
                if target and target[1] == "MonoBehaviour":
                    g = re.search(r"guid: ([0-9a-f]{32})", target[2].get("m_Script", ""))
                    tscript = known.get(g.group(1), (None,))[0] if g else None
                tname = tscript or (target[1] if target else None)
                if tname != t:
                    errors.append(f"{name} {fid}: {k} ({t}) refers to a {tname}")
        if name == "DragonPathLabel" and fields.get("label") not in BUILTIN_LABELS:
            errors.append(f"DragonPathLabel {fid}: label {fields.get('label')!r} is not built in")
        if name == "DragonPathLabel":
            kinds = [docs[c][1] for c in owner.get(refs(fields["m_GameObject"])[0], set())]
            if "MeshFilter" not in kinds:
                errors.append(f"DragonPathLabel {fid}: on an object without a mesh")
        if name == "DragonPathDirector":
            story = [s[2:] for s in fields.get("story", "").split("\n") if s.startswith("- ")]
            if not story or any(s not in DEFAULT_ACTIONS for s in story):
                errors.append(f"DragonPathDirector {fid}: story {story} is not of the built-in actions")
        if name == "DragonPathScene" and fields.get("fileName") != bake_default:
            errors.append(f"DragonPathScene {fid}: fileName {fields.get('fileName')!r} is not the bake window's {bake_default!r}")
    return [f"{path}: {e}" for e in errors]


def main():
    known = scripts()
    scenes = sorted((PKG / "Samples~").rglob("*.unity"))
    if not scenes:
        print("unity_scene_check: no sample scene", file=sys.stderr)
        return 1
    errors = []
    for s in scenes:
        errors += check(s.relative_to(ROOT), s.read_text(), known)
    if "--self-test" in sys.argv:
        text = scenes[0].read_text()
        director = re.search(r"guid: (\w+)", (PKG / "Runtime/Components/DragonPathDirector.cs.meta").read_text()).group(1)
        flight = re.search(r"  flight: \{fileID: (\d+)\}", text).group(1)
        scene = re.search(r"  scene: \{fileID: (\d+)\}", text).group(1)
        mutants = {
            "a wrong script GUID": text.replace(director, "0" * 32),
            "a misspelled field": text.replace("  replanMetres:", "  replanMeters:"),
            "the flight wired to the scene component": text.replace(f"  flight: {{fileID: {flight}}}", f"  flight: {{fileID: {scene}}}"),
            "a dangling reference": text.replace(f"  flight: {{fileID: {flight}}}", "  flight: {fileID: 999999}"),
            "no main camera": text.replace("m_TagString: MainCamera", "m_TagString: Untagged"),
            "an unknown label": text.replace("label: water", "label: lava"),
            "a component left out of its GameObject's list": re.sub(r"  - component: \{fileID: \d+\}\n", "", text, count=1),
            "a file the bake does not write": text.replace("fileName: scene.dpscene", "fileName: campus.dpscene"),
            "a story that is not a list": re.sub(r"  story:\n(  - \w+\n)+", "  story: sleep\n", text),
            "a number that is not one": text.replace("  replanMetres: 1", "  replanMetres: one"),
            "a disabled main camera": re.sub(r"(Camera:\n(?:  .*\n)*?  m_Enabled: )1", r"\g<1>0", text, count=1),
            "a script that is no MonoBehaviour": text.replace(director, re.search(r"guid: (\w+)", (PKG / "Runtime/Core/SceneRegistration.cs.meta").read_text()).group(1)),
            "two roots in one place": text.replace("m_RootOrder: 1\n", "m_RootOrder: 0\n", 1),
            "a material that is not built in": text.replace("{fileID: 10303, guid: 0000000000000000f000000000000000", "{fileID: 2100000, guid: 0123456789abcdef0123456789abcdef", 1),
        }
        for what, m in mutants.items():
            if m == text:
                errors.append(f"self-test: the mutant '{what}' changed nothing")
            elif not check("mutant", m, known):
                errors.append(f"self-test: the mutant '{what}' was not refused")
    for e in errors:
        print(e, file=sys.stderr)
    if not errors:
        print(f"unity_scene_check: {len(scenes)} sample scene(s) consistent" + (f" (and {len(mutants)} broken copies refused)" if "--self-test" in sys.argv else ""))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
