using UnityEngine;

namespace DragonPath
{
    /// <summary>Labels a mesh for the editor bake window (ground, grass, water, tree, building,
    /// road, rock, or your own).</summary>
    public class DragonPathLabel : MonoBehaviour
    {
        public string label = "ground";
    }
}
