"""A live run for a user interface: the simulation in a background thread, commands in, snapshots out.

    commands   what a view sends: LiveSettings and the commands (Apply, Play, Pause, Step, ...)
    snapshots  what it reads back: LiveSnapshot (latest wins) and LiveEvent (ordered, never dropped)
    pacing     simulated time kept to wall-clock time x speed
    windows    the plot windows (envelope-decimated) and the live metrics of a log
    run        LiveRun, the thread that owns every Simulation
    remote     RemoteRun, a LiveRun in a worker process (RunWorkers), through the same interface
    interface  Run, that interface: what a view may do with either

Nothing here imports a GUI toolkit.
"""

from .commands import MAX_LIVE_STEPS as MAX_LIVE_STEPS
from .commands import MAX_PLOT_WINDOW as MAX_PLOT_WINDOW
from .commands import MODES as MODES
from .commands import Apply as Apply
from .commands import ChangeRobot as ChangeRobot
from .commands import Command as Command
from .commands import Kick as Kick
from .commands import LiveSettings as LiveSettings
from .commands import Mode as Mode
from .commands import Open as Open
from .commands import Pause as Pause
from .commands import Pin as Pin
from .commands import Play as Play
from .commands import Pull as Pull
from .commands import Reset as Reset
from .commands import Resume as Resume
from .commands import Seek as Seek
from .commands import Step as Step
from .commands import Unpin as Unpin
from .interface import Run as Run
from .pacing import steps_due as steps_due
from .remote import RemoteRun as RemoteRun
from .remote import RunWorkers as RunWorkers
from .run import REFERENCE_CACHE as REFERENCE_CACHE
from .run import LiveRun as LiveRun
from .snapshots import LiveEvent as LiveEvent
from .snapshots import LiveSnapshot as LiveSnapshot
from .snapshots import RunView as RunView
from .snapshots import Status as Status
from .snapshots import robot_key as robot_key
