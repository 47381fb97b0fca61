using UnityEngine;

namespace DragonPath
{
    /// <summary>Labels a mesh for the editor bake window (ground, grass, water, tree, building,
    /// road, rock, or your own).</summary>
    [DisallowMultipleComponent]
    [AddComponentMenu("DragonPath/Dragon Path Label")]
    [HelpURL(DragonPathDocs.Label)]
    public class DragonPathLabel : MonoBehaviour
    {
        [Tooltip("What the surface is, for the bake: its triangles get this label (built-in: ground, grass, water, tree, building, road, rock; any other name becomes a label of its own). Applies to this object's meshes and to its children's, down to a child with a label of its own.")]
        [DragonPathLabelName]
        public string label = "ground";

        /// <summary>The labels the bake and the location-compatibility prior know (their indices
        /// are <see cref="DragonPathWorld.LabelGround"/> … <see cref="DragonPathWorld.LabelRock"/>).</summary>
        public static string[] BuiltInLabels
        {
            get { return new[] { "ground", "grass", "water", "tree", "building", "road", "rock" }; }
        }
    }
}
