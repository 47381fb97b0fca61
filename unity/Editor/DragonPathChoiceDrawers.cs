// Drop-downs instead of free strings: a [DragonPathAction] field lists the action names of its
// scene's baked file (read through the bindings, cached until the file changes), a
// [DragonPathLabelName] field offers the built-in labels beside the text. The choices are made by
// the runtime's InspectorChoices / ActionNameCache (tested under Mono); these drawers only
// type-check here (UnityEditor cannot run outside Unity).
using System.IO;
using UnityEditor;
using UnityEngine;

namespace DragonPath.Editor
{
    [CustomPropertyDrawer(typeof(DragonPathActionAttribute))]
    public class DragonPathActionDrawer : PropertyDrawer
    {
        public override void OnGUI(Rect position, SerializedProperty property, GUIContent label)
        {
            if (property.propertyType != SerializedPropertyType.String)
            {
                // Misplaced attribute: draw the field as Unity would, rather than nothing.
                EditorGUI.PropertyField(position, property, label);
                return;
            }
            var attr = (DragonPathActionAttribute)attribute;
            string why;
            var names = ActionNames(property, attr, out why);
            label = EditorGUI.BeginProperty(position, label, property);
            if (names == null || property.hasMultipleDifferentValues)
            {
                // No readable scene (none assigned, not baked yet, plugin missing) or several
                // objects with different values: a text field, with the reason on hover.
                var shown = new GUIContent(label.text, names == null ? "Actions not listed: " + why : label.tooltip);
                EditorGUI.BeginChangeCheck();
                var typed = EditorGUI.TextField(position, shown, property.stringValue);
                if (EditorGUI.EndChangeCheck()) property.stringValue = typed;
            }
            else
            {
                string[] texts;
                int index;
                var values = InspectorChoices.Options(names, property.stringValue, attr.allowNone, out texts, out index);
                var options = new GUIContent[texts.Length];
                for (int i = 0; i < texts.Length; i++) options[i] = new GUIContent(texts[i]);
                EditorGUI.BeginChangeCheck();
                int chosen = EditorGUI.Popup(position, label, index, options);
                if (EditorGUI.EndChangeCheck() && chosen >= 0 && chosen < values.Length) property.stringValue = values[chosen];
            }
            EditorGUI.EndProperty();
        }

        /// <summary>The actions of the scene the field belongs to: the object itself when it is a
        /// <see cref="DragonPathScene"/> and no field is named, else the named field's.</summary>
        static string[] ActionNames(SerializedProperty property, DragonPathActionAttribute attr, out string why)
        {
            DragonPathScene scene = null;
            if (attr.sceneField.Length == 0) scene = property.serializedObject.targetObject as DragonPathScene;
            else
            {
                var field = property.serializedObject.FindProperty(attr.sceneField);
                if (field != null) scene = field.objectReferenceValue as DragonPathScene;
            }
            if (scene == null)
            {
                why = attr.sceneField.Length == 0 ? "not on a DragonPathScene" : "assign " + attr.sceneField + " first";
                return null;
            }
            if (string.IsNullOrEmpty(scene.fileName))
            {
                why = "the scene has no file name";
                return null;
            }
            return ActionNameCache.Read(Path.Combine(Application.streamingAssetsPath, scene.fileName), out why);
        }
    }

    [CustomPropertyDrawer(typeof(DragonPathLabelNameAttribute))]
    public class DragonPathLabelNameDrawer : PropertyDrawer
    {
        const float MenuWidth = 18f;
        static readonly string[] s_builtIn = DragonPathLabel.BuiltInLabels;

        public override void OnGUI(Rect position, SerializedProperty property, GUIContent label)
        {
            if (property.propertyType != SerializedPropertyType.String)
            {
                EditorGUI.PropertyField(position, property, label);
                return;
            }
            label = EditorGUI.BeginProperty(position, label, property);
            var field = EditorGUI.PrefixLabel(position, label);
            var text = new Rect(field.x, field.y, field.width - MenuWidth - 2f, field.height);
            var menu = new Rect(field.xMax - MenuWidth, field.y, MenuWidth, field.height);
            EditorGUI.BeginChangeCheck();
            var typed = EditorGUI.TextField(text, property.stringValue);
            if (EditorGUI.EndChangeCheck()) property.stringValue = typed;
            // A combo box: labels are open-ended, so typing stays; the menu fills in a built-in one.
            int current = System.Array.IndexOf(s_builtIn, property.stringValue);
            EditorGUI.BeginChangeCheck();
            int chosen = EditorGUI.Popup(menu, current, s_builtIn);
            if (EditorGUI.EndChangeCheck() && chosen >= 0) property.stringValue = s_builtIn[chosen];
            EditorGUI.EndProperty();
        }
    }
}
