// What Unity users expect of every component (as the A* Pathfinding Project's and Mercuna's
// have): one per GameObject, a place in Add Component ▸ DragonPath, a help button that opens an
// existing section of the documentation, and a tooltip on every inspector field. Read by
// reflection from the attributes as Unity reads them (the stubs keep their arguments).
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Reflection;
using System.Text.RegularExpressions;
using DragonPath;
using UnityEngine;

static class ConventionTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    /// <summary>The fields Unity serializes and shows: public instance fields and [SerializeField]
    /// private ones, not [NonSerialized] or [HideInInspector].</summary>
    internal static IEnumerable<FieldInfo> InspectorFields(Type t)
    {
        const BindingFlags all = BindingFlags.Instance | BindingFlags.Public | BindingFlags.NonPublic | BindingFlags.DeclaredOnly;
        foreach (var f in t.GetFields(all))
        {
            if (f.IsNotSerialized || f.IsDefined(typeof(HideInInspector), true)) continue;
            if (f.IsPublic || f.IsDefined(typeof(SerializeField), true)) yield return f;
        }
    }

    /// <summary>GitHub's heading anchors: lower case, punctuation other than hyphens dropped,
    /// spaces to hyphens.</summary>
    internal static HashSet<string> Anchors(string markdown)
    {
        var set = new HashSet<string>();
        foreach (var line in markdown.Split('\n'))
        {
            var m = Regex.Match(line, @"^#+\s+(.*?)\s*$");
            if (!m.Success) continue;
            var text = m.Groups[1].Value.Replace("`", "").ToLowerInvariant();
            set.Add(Regex.Replace(Regex.Replace(text, @"[^\w\- ]", ""), " ", "-"));
        }
        return set;
    }

    static void Components()
    {
        var components = typeof(DragonPathScene).Assembly.GetTypes()
            .Where(t => t.Namespace == "DragonPath" && typeof(MonoBehaviour).IsAssignableFrom(t) && !t.IsAbstract).OrderBy(t => t.Name).ToArray();
        Expect(components.Length >= 5, "the runtime's components found (" + components.Length + ")");
        // (One assembly holds the package, the stubs and the tests here: the package's namespace.)
        // The test runs from the repository root (as test.sh does).
        var doc = "unity/Documentation~/index.md";
        Expect(File.Exists(doc), "the documentation page is at " + doc + " (run from the repository root)");
        var anchors = File.Exists(doc) ? Anchors(File.ReadAllText(doc)) : new HashSet<string>();
        foreach (var f in typeof(DragonPathDocs).GetFields(BindingFlags.Public | BindingFlags.Static))
        {
            var url = (string)f.GetValue(null);
            int at = url.IndexOf('#');
            Expect(at < 0 || anchors.Contains(url.Substring(at + 1)), "DragonPathDocs." + f.Name + " names a heading of the page (" + url + ")");
        }
        foreach (var t in components)
        {
            Expect(t.IsDefined(typeof(DisallowMultipleComponent), false), t.Name + " is [DisallowMultipleComponent]");
            var menu = (AddComponentMenu)t.GetCustomAttributes(typeof(AddComponentMenu), false).FirstOrDefault();
            Expect(menu != null && menu.componentMenu.StartsWith("DragonPath/"), t.Name + " is under Add Component ▸ DragonPath (" + (menu != null ? menu.componentMenu : "none") + ")");
            var help = (HelpURLAttribute)t.GetCustomAttributes(typeof(HelpURLAttribute), false).FirstOrDefault();
            string url = help != null ? help.URL : "";
            int hash = url.IndexOf('#');
            Expect(url.StartsWith(DragonPathDocs.Page + "#") && anchors.Contains(url.Substring(hash + 1)),
                t.Name + "'s [HelpURL] opens a section of the documentation page that exists (" + url + ")");
            foreach (var f in InspectorFields(t))
            {
                var tip = (TooltipAttribute)f.GetCustomAttributes(typeof(TooltipAttribute), true).FirstOrDefault();
                Expect(tip != null && tip.tooltip.Trim().Length > 10, t.Name + "." + f.Name + " has a [Tooltip]");
            }
        }
    }

    /// <summary>The checks above must be able to fail: a class without the attributes, fields
    /// without tooltips, anchors of headings only.</summary>
    class Bare : MonoBehaviour
    {
        public float plain = 1f;
        [SerializeField] float _hidden = 2f;
        [NonSerialized] public float notShown = 3f;
        [HideInInspector] public float hidden = 4f;
        internal float Sum { get { return _hidden + notShown + hidden; } }
    }

    static void ChecksCanFail()
    {
        var t = typeof(Bare);
        Expect(!t.IsDefined(typeof(DisallowMultipleComponent), false) && !t.IsDefined(typeof(HelpURLAttribute), false),
            "control: a bare MonoBehaviour has neither attribute");
        var names = string.Join(",", InspectorFields(t).Select(f => f.Name).OrderBy(n => n).ToArray());
        Expect(names == "_hidden,plain", "inspector fields: public and [SerializeField], not [NonSerialized] or [HideInInspector] (" + names + ")");
        var a = Anchors("# DragonPath for Unity\ntext # not a heading\n### `DragonPathScene`\n## Events: order, threads\n");
        Expect(a.SetEquals(new[] { "dragonpath-for-unity", "dragonpathscene", "events-order-threads" }),
            "heading anchors as GitHub makes them: " + string.Join(" ", a.ToArray()));
    }

    static string ManifestString(string json, string key)
    {
        var m = Regex.Match(json, "\"" + key + "\"\\s*:\\s*\"([^\"]*)\"");
        return m.Success ? m.Groups[1].Value : null;
    }

    /// <summary>The manifest's links point where the help buttons do, at files the package has.</summary>
    static void Manifest()
    {
        const string manifest = "unity/package.json";
        Expect(File.Exists(manifest), "the manifest is at " + manifest);
        if (!File.Exists(manifest)) return;
        var json = File.ReadAllText(manifest);
        Expect(ManifestString(json, "documentationUrl") == DragonPathDocs.Page, "documentationUrl is the page the [HelpURL]s open");
        var root = DragonPathDocs.Page.Substring(0, DragonPathDocs.Page.Length - "Documentation~/index.md".Length);
        foreach (var key in new[] { "changelogUrl", "licensesUrl" })
        {
            var url = ManifestString(json, key) ?? "";
            Expect(url.StartsWith(root) && File.Exists("unity/" + url.Substring(root.Length)), key + " names a file of the package (" + url + ")");
        }
        Expect(!string.IsNullOrEmpty(ManifestString(json, "license")), "the manifest has a license entry");
        Expect(File.Exists("unity/LICENSE.md") && File.Exists("unity/Third Party Notices.md"), "LICENSE.md and Third Party Notices.md are in the package");
    }

    public static void Run()
    {
        ChecksCanFail();
        Components();
        Manifest();
    }
}
