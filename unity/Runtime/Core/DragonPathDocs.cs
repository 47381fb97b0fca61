// Where the components' help buttons ([HelpURL]) and the package manifest's documentationUrl
// point: one place to change when the documentation moves.
namespace DragonPath
{
    /// <summary>Addresses of the package's documentation (<c>Documentation~/index.md</c> as the
    /// repository host renders it). Constants, so attributes can use them.</summary>
    public static class DragonPathDocs
    {
        /// <summary>The package's documentation page; <c>#anchor</c>s are its headings, lower
        /// case, spaces as hyphens (the convention tests check that every anchor used exists).</summary>
        public const string Page = "https://github.com/dragonpath/dragonpath/blob/main/unity/Documentation~/index.md";
        public const string Scene = Page + "#dragonpathscene";
        public const string Director = Page + "#dragonpathdirector";
        public const string Flight = Page + "#dragonflight";
        public const string Label = Page + "#dragonpathlabel";
        public const string SpatialMap = Page + "#dragonpathspatialmap";
        public const string Events = Page + "#events";
    }
}
