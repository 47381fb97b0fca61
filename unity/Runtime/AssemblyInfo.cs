// The Editor's drawers use the runtime's engine-independent helpers (InspectorChoices,
// ActionNameCache) without making them public API.
using System.Runtime.CompilerServices;

[assembly: InternalsVisibleTo("DragonPath.Editor")]
