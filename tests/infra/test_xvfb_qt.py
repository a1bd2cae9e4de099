"""A real Qt window on a real (virtual) X screen, with Mesa's software OpenGL, screenshotted to artifacts/."""

from __future__ import annotations

import os

from PySide6.QtGui import QColor, QGuiApplication
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget


def test_qt_runs_on_the_xvfb_display_with_the_xcb_platform(qapp, xvfb_display):
    assert os.environ["DISPLAY"] == xvfb_display
    assert QGuiApplication.platformName() == "xcb"
    screen = QGuiApplication.primaryScreen().geometry()
    assert (screen.width(), screen.height()) == (1600, 1000)


def test_a_shown_widget_can_be_screenshotted_to_artifacts(qtbot, artifacts_dir):
    widget = QWidget()
    widget.setWindowTitle("LSys Studio infra check")
    widget.setStyleSheet("background: rgb(20, 120, 200);")
    layout = QVBoxLayout(widget)
    layout.addWidget(QLabel("LSys Studio under Xvfb"))
    widget.resize(400, 240)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)

    pixmap = widget.grab()
    path = artifacts_dir / "infra-xvfb-widget.png"
    assert pixmap.save(str(path))
    assert path.stat().st_size > 0
    image = pixmap.toImage()
    assert (image.width(), image.height()) == (400, 240)
    assert image.pixelColor(5, 5) == QColor(20, 120, 200)  # really painted, not a blank buffer


class _ClearWidget(QOpenGLWidget):
    def initializeGL(self) -> None:
        self.gl = self.context().functions()
        self.gl.glClearColor(1.0, 0.5, 0.0, 1.0)

    def paintGL(self) -> None:
        self.gl.glClear(0x4000)  # GL_COLOR_BUFFER_BIT


def test_opengl_renders_in_software_under_xvfb(qtbot, artifacts_dir):
    widget = _ClearWidget()
    widget.resize(200, 120)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    assert widget.isValid(), "no OpenGL context: Mesa (libgl1-mesa-dri) missing?"

    image = widget.grabFramebuffer()
    assert image.save(str(artifacts_dir / "infra-xvfb-opengl.png"))
    color = image.pixelColor(100, 60)
    assert color.red() == 255 and color.green() in (127, 128) and color.blue() == 0
