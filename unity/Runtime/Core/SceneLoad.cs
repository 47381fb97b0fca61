// A scene loading on a worker thread for an owner on the main thread (DragonPathScene): the file
// is read and parsed by the library off the render thread, the handle is handed over when it is
// done, a failure is kept as the load's Error (never an unobserved task exception), and disposing
// cancels: a scene that arrives afterwards is freed at once.
using System;
using System.Threading;
using System.Threading.Tasks;

namespace DragonPath
{
    public enum SceneLoadStatus
    {
        /// <summary>Nothing asked for yet (a DragonPathScene before its Awake).</summary>
        NotStarted,
        Loading,
        Loaded,
        /// <summary>See the load's Error.</summary>
        Failed,
        /// <summary>Disposed (or its owner destroyed) before the scene arrived.</summary>
        Cancelled,
    }

    /// <summary>A scene loading on a worker thread. Poll <see cref="Status"/> (e.g. each frame)
    /// and read <see cref="Scene"/> or <see cref="Error"/> once it is no longer Loading; the
    /// scene belongs to this load and <see cref="Dispose"/> frees it, or frees it when it arrives
    /// if the load is still running. Thread-safe.</summary>
    public sealed class SceneLoad : IDisposable
    {
        readonly object _lock = new object();
        readonly CancellationTokenSource _cancel;
        readonly Task<SceneData> _task;
        SceneLoadStatus _status = SceneLoadStatus.Loading;
        SceneData _scene;
        Exception _error;
        bool _disposed;

        /// <summary>Starts reading and loading <paramref name="path"/> on a worker thread
        /// (<see cref="SceneData.FromFileAsync"/>).</summary>
        public static SceneLoad FromFile(string path)
        {
            var cancel = new CancellationTokenSource();
            return new SceneLoad(SceneData.FromFileAsync(path, cancel.Token), cancel);
        }

        /// <summary>Starts loading .dpscene bytes on a worker thread (do not change them meanwhile).</summary>
        public static SceneLoad FromBytes(byte[] bytes)
        {
            var cancel = new CancellationTokenSource();
            return new SceneLoad(SceneData.FromBytesAsync(bytes, cancel.Token), cancel);
        }

        /// <summary>A load that is already over: <paramref name="scene"/> (owned by it from now on),
        /// or failed with <paramref name="error"/>. For owners that loaded synchronously.</summary>
        internal static SceneLoad Completed(SceneData scene, Exception error)
        {
            var tcs = new TaskCompletionSource<SceneData>();
            if (error != null) tcs.SetException(error);
            else tcs.SetResult(scene);
            return new SceneLoad(tcs.Task, new CancellationTokenSource());
        }

        /// <summary>Waits for <paramref name="task"/> (tests give one they complete themselves);
        /// <paramref name="cancel"/> is cancelled on Dispose.</summary>
        internal SceneLoad(Task<SceneData> task, CancellationTokenSource cancel)
        {
            _task = task;
            _cancel = cancel;
            // Runs on the thread that completes the task (at once if it is already complete).
            task.ContinueWith(Arrive, CancellationToken.None, TaskContinuationOptions.ExecuteSynchronously, TaskScheduler.Default);
        }

        /// <summary>The worker's task (tests watch what happens to a late scene).</summary>
        internal Task<SceneData> Worker { get { return _task; } }

        void Arrive(Task<SceneData> t)
        {
            SceneData late = null;
            lock (_lock)
            {
                if (t.Status == TaskStatus.RanToCompletion)
                {
                    if (_disposed) late = t.Result;
                    else
                    {
                        _scene = t.Result;
                        _status = SceneLoadStatus.Loaded;
                    }
                }
                else if (t.IsFaulted)
                {
                    // Reading Exception observes it: no UnobservedTaskException later.
                    var e = t.Exception.Flatten();
                    _error = e.InnerExceptions.Count == 1 ? e.InnerExceptions[0] : e;
                    if (!_disposed) _status = SceneLoadStatus.Failed;
                }
                else if (!_disposed) _status = SceneLoadStatus.Cancelled;
                Monitor.PulseAll(_lock);
            }
            if (late != null) late.Dispose();
        }

        public SceneLoadStatus Status { get { lock (_lock) return _status; } }

        /// <summary>The loaded scene once <see cref="Status"/> is Loaded (null before, and after
        /// Dispose). Owned by this load.</summary>
        public SceneData Scene { get { lock (_lock) return _scene; } }

        /// <summary>Why the load failed (Status Failed): the file's exception or a
        /// <see cref="DragonPathException"/>.</summary>
        public Exception Error { get { lock (_lock) return _error; } }

        /// <summary>Blocks until the load is no longer Loading, up to <paramref name="timeoutMs"/>;
        /// false on timeout. For tests, tools and loading screens, not for the render thread.</summary>
        public bool Wait(int timeoutMs)
        {
            var end = DateTime.UtcNow.AddMilliseconds(timeoutMs);
            lock (_lock)
            {
                while (_status == SceneLoadStatus.Loading)
                {
                    var left = end - DateTime.UtcNow;
                    if (left <= TimeSpan.Zero) return false;
                    Monitor.Wait(_lock, left);
                }
                return true;
            }
        }

        /// <summary>Frees the scene, or cancels the load: the worker stops at its next step and a
        /// scene that still arrives is freed. Status becomes Cancelled if it was Loading.</summary>
        public void Dispose()
        {
            SceneData scene;
            lock (_lock)
            {
                if (_disposed) return;
                _disposed = true;
                scene = _scene;
                _scene = null;
                if (_status == SceneLoadStatus.Loading) _status = SceneLoadStatus.Cancelled;
                Monitor.PulseAll(_lock);
            }
            _cancel.Cancel();
            if (scene != null) scene.Dispose();
        }
    }
}
