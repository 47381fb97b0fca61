using System;
using UnityEngine.Events;

namespace DragonPath
{
    [Serializable]
    public class ActionEvent : UnityEvent<string> { }
}
