"""The animation `rne.plot.animate` returns, and its blitted ``save`` (imports matplotlib).

matplotlib's ``Animation.save`` renders the whole figure twice per frame (a
draw after the frame's update, then ``savefig`` into the writer), which for a
3D Axes is the panes, the grid and the ticks again every time.  Here the
figure is rendered once without the robot, and each frame restores that
background and draws only the moving artists on it; the writers are
matplotlib's own ``PillowWriter`` (GIF) and ``FFMpegWriter`` (MP4 and other
video files, where ffmpeg is installed), fed the canvas's pixels.
"""

from __future__ import annotations

import numpy as np
from matplotlib import rcParams
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

__all__ = ["RobotAnimation"]


class RobotAnimation(FuncAnimation):
    """A `matplotlib.animation.FuncAnimation` whose `save` draws only what moves.

    Parameters
    ----------
    fig : matplotlib Figure
    update : callable
        ``update(k)`` moves the artists to frame ``k`` and returns them.
    count : int
        Number of frames.
    artists : list of matplotlib Artist
        Everything ``update`` moves; the rest of the figure is still.
    interval : float
        Delay between frames on screen [ms]; ``save`` writes ``1000 / interval``
        frames per second unless given ``fps``.
    blit : bool
        Blit on screen (matplotlib's ``blit``).

    Attributes
    ----------
    figure : matplotlib Figure
    count : int
        Number of frames.
    fps : float
        Frames per second `save` writes by default [1/s].
    """

    figure: Figure
    count: int
    fps: float

    def __init__(self, fig, update, count, artists, interval, blit):
        self.figure, self.count, self.moving = fig, count, list(artists)
        self.fps = 1000.0 / interval
        self._update = update
        super().__init__(fig, update, frames=count, interval=interval, blit=blit)

    def save(self, filename, writer=None, fps=None, dpi=None, codec=None, bitrate=None, extra_args=None,
             metadata=None, extra_anim=None, savefig_kwargs=None, *, progress_callback=None):
        """Write the animation to a file, as `matplotlib.animation.Animation.save`.

        A GIF (``writer`` None or ``'pillow'``, or a ``PillowWriter``) and a
        video by ffmpeg (``'ffmpeg'`` or an ``FFMpegWriter``; the default for
        other file names when ffmpeg is installed) are written blitted: the
        still part of the figure is rendered once, then each frame draws only
        the moving artists.  Any other writer, ``dpi`` other than the
        figure's, ``extra_anim`` or ``savefig_kwargs`` take matplotlib's path.

        Parameters
        ----------
        filename : str or path-like
        writer, fps, dpi, codec, bitrate, extra_args, metadata, extra_anim, savefig_kwargs, progress_callback
            As in `matplotlib.animation.Animation.save`; ``fps`` defaults to
            the animation's own frame rate.
        """
        chosen = self._writer(filename, writer, fps, dpi, codec, bitrate, extra_args, metadata, extra_anim,
                              savefig_kwargs)
        if chosen is None:
            return super().save(filename, writer=writer, fps=fps, dpi=dpi, codec=codec, bitrate=bitrate,
                                extra_args=extra_args, metadata=metadata, extra_anim=extra_anim,
                                savefig_kwargs=savefig_kwargs, progress_callback=progress_callback)
        self._blitted(chosen, filename, progress_callback)

    def _writer(self, filename, writer, fps, dpi, codec, bitrate, extra_args, metadata, extra_anim, savefig_kwargs):
        """The writer of the blitted path, or None for matplotlib's."""
        fig = self.figure
        if extra_anim or savefig_kwargs or (dpi is not None and dpi != fig.dpi):
            return None
        if writer is None:
            writer = "pillow" if str(filename).lower().endswith(".gif") else rcParams["animation.writer"]
        if isinstance(writer, str):
            if writer not in ("pillow", "ffmpeg") or not writers.is_available(writer):
                return None
            options = {k: v for k, v in dict(codec=codec, bitrate=bitrate, extra_args=extra_args,
                                             metadata=metadata).items() if v is not None}
            writer = writers[writer](fps=fps or self.fps, **options)
        elif any(v is not None for v in (fps, codec, bitrate, extra_args, metadata)):
            return None                       # matplotlib's path says what is wrong
        if type(writer) is PillowWriter:
            return writer
        if type(writer) is FFMpegWriter and writer.frame_format == "rgba":
            return writer
        return None

    def _blitted(self, writer, filename, progress_callback):
        fig = self.figure
        shown = fig.canvas
        canvas = shown if isinstance(shown, FigureCanvasAgg) else FigureCanvasAgg(fig)   # a closed figure's is not
        try:
            with writer.saving(fig, filename, fig.dpi):
                self._frames(writer, canvas, progress_callback)
        finally:
            if canvas is not shown:
                fig.set_canvas(shown)

    def _frames(self, writer, canvas, progress_callback):
        """Render the still background once, then every frame on it, into ``writer``."""
        fig = self.figure
        for a in self.moving:
            a.set_visible(False)
        try:
            canvas.draw()
            background = canvas.copy_from_bbox(fig.bbox)
        finally:
            for a in self.moving:
                a.set_visible(True)
        height, width = np.asarray(canvas.buffer_rgba()).shape[:2]
        if type(writer) is FFMpegWriter and tuple(writer.frame_size) != (width, height):
            raise RuntimeError(f"the canvas is {width} x {height} pixels, the video {writer.frame_size}")
        palette = _Palette()
        for k in range(self.count):
            self._update(k)
            canvas.restore_region(background)
            for a in self.moving:
                fig.draw_artist(a)
            rgba = np.asarray(canvas.buffer_rgba())
            if type(writer) is PillowWriter:
                writer._frames.append(palette.frame(rgba))
            else:
                writer._proc.stdin.write(rgba.tobytes())
            if progress_callback is not None:
                progress_callback(k, self.count)


class _Palette:
    """GIF frames in one palette: the first opaque frame's 256 colours (median cut), every frame mapped to it.

    The figure's colours are the same in every frame, so one palette serves
    them all; mapping a frame to a given palette is some 20 times faster than
    choosing a palette per frame, and identical pixels stay identical from
    frame to frame (which the GIF encoder stores once).
    """

    def __init__(self):
        self.image = None

    def frame(self, rgba):
        """A Pillow image of the canvas pixels ``(H, W, 4)``, in the palette when opaque."""
        if rgba[..., 3].min() < 255:             # a transparent figure: Pillow converts it when writing
            return Image.fromarray(rgba.copy())
        im = Image.frombuffer("RGBA", rgba.shape[1::-1], rgba, "raw", "RGBA", 0, 1).convert("RGB")
        if self.image is None:
            self.image = im.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
        return im.quantize(palette=self.image, dither=Image.Dither.NONE)
