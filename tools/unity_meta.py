#!/usr/bin/env python3
"""Writes (or with --check, verifies) the Unity .meta files of the UPM package in unity/.

Unity ignores folders ending in '~' and needs a .meta with a stable GUID beside every other
file and folder of an immutable package. GUIDs are derived from the path, so they never change.
Native plugin metas carry the importer settings that pick platform and CPU.
"""
import hashlib
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unity")

PLUGIN_X64 = """PluginImporter:
  externalObjects: {{}}
  serializedVersion: 2
  iconMap: {{}}
  executionOrder: {{}}
  defineConstraints: []
  isPreloaded: 0
  isOverridable: 0
  isExplicitlyReferenced: 0
  validateReferences: 1
  platformData:
  - first:
      : Any
    second:
      enabled: 0
      settings: {{}}
  - first:
      Editor: Editor
    second:
      enabled: 1
      settings:
        CPU: x86_64
        DefaultValueInitialized: true
        OS: {os}
  - first:
      Standalone: {standalone}
    second:
      enabled: 1
      settings:
        CPU: x86_64
  - first:
      Windows Store Apps: WindowsStoreApps
    second:
      enabled: 0
      settings:
        CPU: AnyCPU
  userData:
  assetBundleName:
  assetBundleVariant:
"""

PLUGIN_WSA_ARM64 = """PluginImporter:
  externalObjects: {}
  serializedVersion: 2
  iconMap: {}
  executionOrder: {}
  defineConstraints: []
  isPreloaded: 0
  isOverridable: 0
  isExplicitlyReferenced: 0
  validateReferences: 1
  platformData:
  - first:
      : Any
    second:
      enabled: 0
      settings: {}
  - first:
      Editor: Editor
    second:
      enabled: 0
      settings:
        DefaultValueInitialized: true
  - first:
      Windows Store Apps: WindowsStoreApps
    second:
      enabled: 1
      settings:
        CPU: ARM64
        DontProcess: false
        PlaceholderPath:
        SDK: UWP
        ScriptingBackend: AnyScriptingBackend
  userData:
  assetBundleName:
  assetBundleVariant:
"""

# Plugins are not committed (built per platform); their metas are, so the import settings are.
PLUGINS = {
    "Runtime/Plugins/x86_64/libdragonpath.so": PLUGIN_X64.format(os="Linux", standalone="Linux64"),
    "Runtime/Plugins/x86_64/dragonpath.dll": PLUGIN_X64.format(os="Windows", standalone="Win64"),
    "Runtime/Plugins/WSA/ARM64/dragonpath.dll": PLUGIN_WSA_ARM64,
}


def guid(rel):
    return hashlib.md5(("com.dragonpath.core/" + rel).encode()).hexdigest()


def body(rel, is_dir):
    head = "fileFormatVersion: 2\nguid: %s\n" % guid(rel)
    if is_dir:
        return head + "folderAsset: yes\nDefaultImporter:\n  externalObjects: {}\n  userData:\n  assetBundleName:\n  assetBundleVariant:\n"
    if rel in PLUGINS:
        return head + PLUGINS[rel]
    if rel.endswith(".cs"):
        return head + "MonoImporter:\n  externalObjects: {}\n  serializedVersion: 2\n  defaultReferences: []\n  executionOrder: 0\n  icon: {instanceID: 0}\n  userData:\n  assetBundleName:\n  assetBundleVariant:\n"
    if rel.endswith(".asmdef"):
        return head + "AssemblyDefinitionImporter:\n  externalObjects: {}\n  userData:\n  assetBundleName:\n  assetBundleVariant:\n"
    return head + "TextScriptImporter:\n  externalObjects: {}\n  userData:\n  assetBundleName:\n  assetBundleVariant:\n"


def wanted():
    out = {}
    for d, dirs, files in os.walk(ROOT):
        dirs[:] = sorted(x for x in dirs if not x.endswith("~"))
        for name in sorted(dirs):
            rel = os.path.relpath(os.path.join(d, name), ROOT)
            out[rel + ".meta"] = body(rel, True)
        for name in sorted(files):
            if name.endswith(".meta") or name.startswith("."):
                continue
            rel = os.path.relpath(os.path.join(d, name), ROOT)
            out[rel + ".meta"] = body(rel, False)
    for rel in PLUGINS:
        out[rel + ".meta"] = body(rel, False)
    return out


def main():
    check = "--check" in sys.argv
    bad = []
    for rel, text in sorted(wanted().items()):
        path = os.path.join(ROOT, rel)
        have = open(path).read() if os.path.exists(path) else None
        if have != text:
            if check:
                bad.append(rel)
            else:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                open(path, "w").write(text)
    # A .meta whose file or folder is gone (e.g. a script that was split or renamed) makes Unity
    # warn and keeps a dead GUID around.
    want = wanted()
    for d, dirs, files in os.walk(ROOT):
        dirs[:] = [x for x in dirs if not x.endswith("~")]
        for name in files:
            rel = os.path.relpath(os.path.join(d, name), ROOT)
            if name.endswith(".meta") and rel not in want:
                if check:
                    bad.append(rel + " (orphan: nothing of that name)")
                else:
                    os.remove(os.path.join(ROOT, rel))
    if bad:
        print("missing or stale Unity .meta files (run tools/unity_meta.py):\n  " + "\n  ".join(bad))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
