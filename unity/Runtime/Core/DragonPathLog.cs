// The native log (dp_set_log_callback) for Unity: the library may call it on any thread (planner
// workers included), so the callback only copies the message into a bounded queue; the main
// thread drains it. IL2CPP can marshal only a static method marked [MonoPInvokeCallback]; the
// delegate is kept in a static field for as long as the library holds its pointer.
using System;
using System.Collections.Generic;
using System.Runtime.InteropServices;
using System.Text;
using DragonPath.Native;
using UnityEngine;

namespace DragonPath
{
    /// <summary>The native library's log messages, queued from any thread and drained on the
    /// main thread. <see cref="Install"/> once (the package's components do it in Awake unless
    /// <see cref="ConsoleForwarding"/> is off), then <see cref="Drain"/> each frame, or let the
    /// components forward to the Console (<see cref="ForwardToConsole"/>). The queue is bounded:
    /// a flood drops the newest messages and counts them (<see cref="Dropped"/>), it never grows
    /// memory without limit. Thread-safe.</summary>
    public static class DragonPathLog
    {
        /// <summary>Messages held until the next <see cref="Drain"/> (by default).</summary>
        public const int DefaultCapacity = 256;
        /// <summary>Longer messages are cut to this many UTF-8 bytes (and end with "…").</summary>
        public const int MaxMessageBytes = 8192;

        struct Entry
        {
            public DpLogLevel Level;
            public string Message;
        }

        // s_lock guards the queue and counters and is never held across a native call or the
        // drain's sink. s_installLock serializes Install/Uninstall; it is taken without s_lock
        // held, because clearing the callback waits for callbacks in flight, which take s_lock.
        static readonly object s_lock = new object();
        static readonly object s_installLock = new object();
        static readonly Queue<Entry> s_queue = new Queue<Entry>();
        static int s_capacity = DefaultCapacity;
        static long s_dropped, s_droppedSinceDrain;
        static volatile uint s_verbosity = (uint)DpLogLevel.Warning;
        // The delegate the library calls: alive while installed (the library has its pointer).
        static DpLogCallback s_callback;
        static bool s_shutdownHooked;
        static int s_forwardedFrame = -1;
        static readonly Action<DpLogLevel, string> s_toConsole = ToConsole;

        /// <summary>True while the callback is set in the library.</summary>
        public static bool Installed { get { lock (s_installLock) return s_callback != null; } }

        /// <summary>The least severe level queued (default <see cref="DpLogLevel.Warning"/>;
        /// <see cref="DpLogLevel.Info"/> adds e.g. every replan's time). Less severe messages are
        /// ignored in the callback, not queued or counted.</summary>
        public static DpLogLevel Verbosity
        {
            get { return (DpLogLevel)s_verbosity; }
            set { s_verbosity = (uint)value; }
        }

        /// <summary>True (default): the package's components install the callback in Awake and
        /// forward drained messages to the Unity Console once a frame. Set it to false before
        /// they wake to drain the queue yourself.</summary>
        public static bool ConsoleForwarding { get; set; } = true;

        /// <summary>Messages the queue had no room for, since the program started.</summary>
        public static long Dropped { get { lock (s_lock) return s_dropped; } }

        /// <summary>Messages waiting for <see cref="Drain"/>.</summary>
        public static int Pending { get { lock (s_lock) return s_queue.Count; } }

        /// <summary>The queue's bound (<see cref="Install"/> sets it).</summary>
        public static int Capacity { get { lock (s_lock) return s_capacity; } }

        /// <summary>Sets the library's log callback to this queue (again: only changes the
        /// capacity). Any thread. The callback is cleared when the domain unloads (the Editor's
        /// script reload: the library outlives the domain) and when the application quits.</summary>
        public static void Install(int capacity = DefaultCapacity)
        {
            if (capacity < 1) throw new ArgumentOutOfRangeException("capacity", capacity, "at least 1");
            lock (s_installLock)
            {
                lock (s_lock) s_capacity = capacity;
                if (s_callback != null) return;
                HookShutdown();
                // Stored before the library can call it, cleared again if it refuses.
                s_callback = OnNativeLog;
                var st = NativeMethods.dp_set_log_callback(s_callback, IntPtr.Zero);
                if (st != DpStatus.Ok)
                {
                    s_callback = null;
                    Dp.Check(st);
                }
            }
        }

        /// <summary>Clears the library's log callback; messages already queued stay for
        /// <see cref="Drain"/>. When it returns no callback is running or will run (the library
        /// waits for those in flight), so the delegate is released. Any thread, but not from a
        /// log callback.</summary>
        public static void Uninstall()
        {
            lock (s_installLock)
            {
                if (s_callback == null) return;
                Dp.Check(NativeMethods.dp_set_log_callback(null, IntPtr.Zero));
                s_callback = null;
            }
        }

        /// <summary>Hands the queued messages to <paramref name="sink"/> in the order they were
        /// queued, on the calling thread (outside any lock: the sink may log or call the library);
        /// then, if messages were dropped since the last drain, one warning saying how many.
        /// Returns the number of queued messages delivered. Allocates nothing when the queue is
        /// empty. An exception from the sink propagates; the rest of that batch is lost.</summary>
        public static int Drain(Action<DpLogLevel, string> sink)
        {
            if (sink == null) throw new ArgumentNullException("sink");
            Entry[] batch;
            long dropped;
            int capacity;
            lock (s_lock)
            {
                if (s_queue.Count == 0 && s_droppedSinceDrain == 0) return 0;
                batch = s_queue.ToArray();
                s_queue.Clear();
                dropped = s_droppedSinceDrain;
                s_droppedSinceDrain = 0;
                capacity = s_capacity;
            }
            foreach (var e in batch) sink(e.Level, e.Message);
            // Dropped messages came after every message of this batch (the queue was full).
            if (dropped > 0)
                sink(DpLogLevel.Warning, dropped + " native log message(s) dropped: the queue (capacity " + capacity +
                    ") was full; drain it more often or install it with a larger capacity");
            return batch.Length;
        }

        /// <summary>Drains into Debug.LogError / LogWarning / Log, at most once per frame
        /// (<c>Time.frameCount</c>), however many components call it. Main thread. The package's
        /// components call it from Update while <see cref="ConsoleForwarding"/> is on.</summary>
        public static void ForwardToConsole()
        {
            int frame = Time.frameCount;
            if (frame == s_forwardedFrame) return;
            s_forwardedFrame = frame;
            Drain(s_toConsole);
        }

        static void ToConsole(DpLogLevel level, string message)
        {
            switch (level)
            {
                case DpLogLevel.Error: Debug.LogError("DragonPath: " + message); break;
                case DpLogLevel.Warning: Debug.LogWarning("DragonPath: " + message); break;
                default: Debug.Log("DragonPath: " + message); break;
            }
        }

        /// <summary>A component woke: install unless forwarding is off. Never throws (a missing
        /// plugin is reported by the component's own first call).</summary>
        internal static void ComponentAwake()
        {
            if (!ConsoleForwarding) return;
            try { Install(); }
            catch (Exception e) { Debug.LogWarning("DragonPath: the native log is not forwarded: " + e.Message); }
        }

        /// <summary>A component's Update: forward once per frame if forwarding is on.</summary>
        internal static void ComponentUpdate()
        {
            if (ConsoleForwarding) ForwardToConsole();
        }

        static void HookShutdown()
        {
            if (s_shutdownHooked) return;
            s_shutdownHooked = true;
            // The Editor reloads scripts in a new domain while the library stays loaded: a stale
            // callback would call into the unloaded domain on the next message.
            AppDomain.CurrentDomain.DomainUnload += (s, e) => UninstallQuietly();
            Application.quitting += UninstallQuietly;
        }

        static void UninstallQuietly()
        {
            try { Uninstall(); }
            catch (Exception) { } // shutting down: nothing to tell
        }

        // Called by the library on any thread. Copies the message (valid during the call only)
        // and returns; never throws into native code.
        [AOT.MonoPInvokeCallback(typeof(DpLogCallback))]
        static void OnNativeLog(IntPtr userdata, uint level, IntPtr message)
        {
            try
            {
                if (level > s_verbosity) return;
                lock (s_lock)
                {
                    // Full: count without copying (a flood costs a lock and an increment).
                    if (s_queue.Count >= s_capacity) { s_dropped++; s_droppedSinceDrain++; return; }
                }
                var text = Copy(message);
                lock (s_lock)
                {
                    if (s_queue.Count >= s_capacity) { s_dropped++; s_droppedSinceDrain++; return; }
                    Entry e;
                    e.Level = (DpLogLevel)level;
                    e.Message = text;
                    s_queue.Enqueue(e);
                }
            }
            catch (Exception) { } // an exception must not unwind into the library
        }

        static string Copy(IntPtr p)
        {
            if (p == IntPtr.Zero) return "";
            int n = 0;
            while (n < MaxMessageBytes && Marshal.ReadByte(p, n) != 0) n++;
            var bytes = new byte[n];
            Marshal.Copy(p, bytes, 0, n);
            var s = Encoding.UTF8.GetString(bytes);
            return n == MaxMessageBytes && Marshal.ReadByte(p, n) != 0 ? s + "…" : s;
        }
    }
}
