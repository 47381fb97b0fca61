// The model interface of the Editor's compatibility flow (Editor/LocationCompatibility.cs), in
// the runtime assembly so that an app's own component can implement it: a MonoBehaviour in an
// Editor-only assembly cannot be added to a GameObject, and a runtime assembly cannot reference
// an Editor-only one.
namespace DragonPath
{
    /// <summary>A model that scores photographs of locations for actions: the library's ONNX
    /// predictor (<c>DragonPath.Editor.Predictor</c>), or the app's own, e.g. a component running
    /// a Unity Sentis worker on the same model, which the Predict Compatibility window takes.</summary>
    public interface ILocationModel
    {
        /// <summary>The actions the model scores, in output column order (they become the new
        /// scene's actions).</summary>
        string[] ActionNames { get; }
        /// <summary>What the values came from (model name and version), recorded in the scene
        /// after <c>engine:</c>.</summary>
        string Source { get; }
        /// <summary>Scores <paramref name="count"/> images of <c>width × height</c> (RGB8, one after
        /// another, rows top to bottom, sRGB as a photograph): writes <c>count ×
        /// ActionNames.Length</c> values in [0, 1], image by image, into <paramref name="values"/>
        /// from <paramref name="offset"/>.</summary>
        void Predict(byte[] rgb, int width, int height, int count, float[] values, int offset);
    }
}
