// The engine-independent half of the Editor's drop-downs (Editor/DragonPathChoiceDrawers.cs): what
// a field may be set to, and the action names of a scene file, read through the bindings and kept
// until the file changes (a drawer asks on every repaint).
using System;
using System.Collections.Generic;
using System.IO;
using UnityEngine;

namespace DragonPath
{
    /// <summary>Draws a string field as a drop-down of the action names of a scene (the Editor's
    /// drawer reads them from the assigned <see cref="DragonPathScene"/>'s file in StreamingAssets).
    /// On a <c>string[]</c> field each element gets the drop-down. A name the scene lacks stays
    /// selectable (marked), so nothing is lost when the scene is rebaked; without a readable
    /// scene the field is a text field.</summary>
    [AttributeUsage(AttributeTargets.Field, Inherited = true, AllowMultiple = false)]
    public sealed class DragonPathActionAttribute : PropertyAttribute
    {
        /// <summary>The name of the field (on the same object) that holds the
        /// <see cref="DragonPathScene"/>; empty: the object itself is the scene.</summary>
        public readonly string sceneField;
        /// <summary>Whether the empty string ("(none)") is a choice.</summary>
        public readonly bool allowNone;

        public DragonPathActionAttribute() : this("", false) { }
        public DragonPathActionAttribute(string sceneField) : this(sceneField, false) { }
        public DragonPathActionAttribute(string sceneField, bool allowNone)
        {
            this.sceneField = sceneField ?? "";
            this.allowNone = allowNone;
        }
    }

    /// <summary>Draws a string field as a text field with a drop-down of the bake's built-in
    /// labels (<see cref="DragonPathLabel.BuiltInLabels"/>) beside it: labels are open-ended (any
    /// other name becomes a label of its own), so typing stays possible.</summary>
    [AttributeUsage(AttributeTargets.Field, Inherited = true, AllowMultiple = false)]
    public sealed class DragonPathLabelNameAttribute : PropertyAttribute { }

    /// <summary>The choices of a drop-down: values and what the menu shows for them.</summary>
    internal static class InspectorChoices
    {
        public const string NoneText = "(none)";
        public const string MissingSuffix = " (not in the scene)";

        /// <summary>The values offered for a field holding <paramref name="current"/>: "" first
        /// when <paramref name="allowNone"/>, then <paramref name="names"/>, then
        /// <paramref name="current"/> if it is none of those (so it stays as it is until
        /// changed); <paramref name="texts"/> are the menu's texts, <paramref name="index"/> is
        /// the current value's. A name matches case-insensitively, as the library finds actions.</summary>
        public static string[] Options(string[] names, string current, bool allowNone, out string[] texts, out int index)
        {
            current = current ?? "";
            var values = new List<string>();
            var shown = new List<string>();
            if (allowNone) { values.Add(""); shown.Add(NoneText); }
            foreach (var n in names) { values.Add(n); shown.Add(n); }
            index = -1;
            for (int i = 0; i < values.Count && index < 0; i++)
                if (values[i] == current) index = i;
            for (int i = 0; i < values.Count && index < 0; i++)
                if (values[i].Length > 0 && string.Equals(values[i], current, StringComparison.OrdinalIgnoreCase)) index = i;
            if (index < 0)
            {
                values.Add(current);
                shown.Add(current.Length == 0 ? NoneText + MissingSuffix : current + MissingSuffix);
                index = values.Count - 1;
            }
            texts = shown.ToArray();
            return values.ToArray();
        }
    }

    /// <summary>The action names of .dpscene files, read through the bindings (the scene is
    /// loaded, asked, freed) and cached by path until the file's size or write time changes.
    /// Main thread (the Editor's).</summary>
    internal static class ActionNameCache
    {
        sealed class Entry
        {
            public DateTime written;
            public long length;
            public string[] names;
            public string error;
        }

        static readonly Dictionary<string, Entry> s_entries = new Dictionary<string, Entry>();

        /// <summary>Files read since start (for tests: a cached read reads nothing).</summary>
        public static int Reads { get; private set; }

        /// <summary>The names, or null with <paramref name="error"/> saying why (no such file, not
        /// a scene, the library missing).</summary>
        public static string[] Read(string path, out string error)
        {
            error = null;
            var info = new FileInfo(path);
            if (!info.Exists)
            {
                error = "no file " + path;
                return null;
            }
            Entry e;
            if (s_entries.TryGetValue(path, out e) && e.written == info.LastWriteTimeUtc && e.length == info.Length)
            {
                error = e.error;
                return e.names;
            }
            e = new Entry { written = info.LastWriteTimeUtc, length = info.Length };
            Reads++;
            try
            {
                using (var scene = SceneData.FromFile(path)) e.names = scene.ActionNames;
            }
            catch (Exception x)
            {
                // DragonPathException, I/O, or DllNotFoundException before the plugin is in place.
                e.error = x.Message;
            }
            s_entries[path] = e;
            error = e.error;
            return e.names;
        }
    }
}
