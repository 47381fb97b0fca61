// The Editor drop-downs' engine-independent half: the choices a field gets, the action names read
// from a scene file (cached until it changes), the labels; the drawers themselves only type-check.
using System;
using System.IO;
using System.Linq;
using System.Reflection;
using DragonPath;
using UnityEngine;

static class ChoiceTests
{
    static void Expect(bool ok, string what) { BindingTests.Expect(ok, what); }

    static void Options()
    {
        var names = new[] { "drink", "eat", "sit" };
        string[] texts;
        int index;
        var values = InspectorChoices.Options(names, "eat", false, out texts, out index);
        Expect(string.Join(",", values) == "drink,eat,sit" && index == 1, "a scene's action is chosen as it is");
        values = InspectorChoices.Options(names, "Sit", false, out texts, out index);
        Expect(values.Length == 3 && index == 2, "matched case-insensitively, as the library finds actions");
        values = InspectorChoices.Options(names, "dance", false, out texts, out index);
        Expect(values.Length == 4 && values[3] == "dance" && index == 3 && texts[3] == "dance" + InspectorChoices.MissingSuffix,
            "a name the scene lacks stays, marked (" + texts[3] + ")");
        values = InspectorChoices.Options(names, "", true, out texts, out index);
        Expect(values[0] == "" && texts[0] == InspectorChoices.NoneText && index == 0 && values.Length == 4, "(none) first when allowed, chosen for empty");
        values = InspectorChoices.Options(names, "", false, out texts, out index);
        Expect(values.Length == 4 && index == 3 && values[3] == "", "empty where none is not allowed is marked missing, not dropped");
    }

    static void NamesFromFile(byte[] bytes)
    {
        var path = Path.Combine(Path.GetTempPath(), "dragonpath-choices-" + Guid.NewGuid().ToString("N") + ".dpscene");
        try
        {
            File.WriteAllBytes(path, bytes);
            string error;
            int reads = ActionNameCache.Reads;
            var names = ActionNameCache.Read(path, out error);
            Expect(names != null && error == null && string.Join(",", names) == "drink,eat,sit,sleep,swim",
                "the scene file's action names, read through the bindings (" + (names != null ? string.Join(",", names) : error) + ")");
            ActionNameCache.Read(path, out error);
            Expect(ActionNameCache.Reads == reads + 1, "read once while the file is unchanged (a drawer asks every repaint)");
            File.WriteAllBytes(path, new byte[] { 1, 2, 3, 4, 5 });
            File.SetLastWriteTimeUtc(path, DateTime.UtcNow.AddMinutes(1));
            names = ActionNameCache.Read(path, out error);
            Expect(ActionNameCache.Reads == reads + 2 && names == null && error != null && error.Contains("ErrCorruptData"),
                "a changed file is read again; not a scene: no names, the reason (" + error + ")");
            File.Delete(path);
            names = ActionNameCache.Read(path, out error);
            Expect(names == null && error != null && error.StartsWith("no file"), "no file: no names, said so");
        }
        finally
        {
            if (File.Exists(path)) File.Delete(path);
        }
    }

    static void Labels(SceneData scene)
    {
        var labels = scene.LabelNames;
        var builtIn = DragonPathLabel.BuiltInLabels;
        Expect(labels.Length >= builtIn.Length && labels.Take(builtIn.Length).SequenceEqual(builtIn),
            "the library's first labels are DragonPathLabel.BuiltInLabels, in index order (" + string.Join(",", labels) + ")");
        Expect(labels[DragonPathWorld.LabelWater] == "water" && labels[DragonPathWorld.LabelRock] == "rock", "and DragonPathWorld's label constants index them");
    }

    static void Marked()
    {
        var story = typeof(DragonPathDirector).GetField("story").GetCustomAttributes(typeof(DragonPathActionAttribute), false).Cast<DragonPathActionAttribute>().FirstOrDefault();
        Expect(story != null && story.sceneField == "scene" && typeof(DragonPathDirector).GetField(story.sceneField) != null && !story.allowNone,
            "the director's story is a drop-down of its scene field's actions");
        var overlay = typeof(DragonPathScene).GetField("overlayAction").GetCustomAttributes(typeof(DragonPathActionAttribute), false).Cast<DragonPathActionAttribute>().FirstOrDefault();
        Expect(overlay != null && overlay.sceneField == "" && overlay.allowNone, "the scene's overlay action: its own actions or none");
        Expect(typeof(DragonPathLabel).GetField("label").IsDefined(typeof(DragonPathLabelNameAttribute), false), "a label's name offers the built-in labels");
    }

    public static void Run(byte[] bytes, SceneData scene)
    {
        Options();
        NamesFromFile(bytes);
        Labels(scene);
        Marked();
    }
}
