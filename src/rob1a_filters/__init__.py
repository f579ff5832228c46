"""Sensor filters of the Rob1A lab (handout chapter 5), as a pure-Python core plus a ROS node.

The core (everything but :mod:`rob1a_filters.node`) never imports rclpy:

* :mod:`~rob1a_filters.linear`: ``FIRFilter``, ``IIRFilter``, ``MovingAverage``, ``FirstOrderIIR``
* :mod:`~rob1a_filters.median`: ``MedianFilter`` (anti-spike)
* :mod:`~rob1a_filters.bias`: ``BiasEstimator``
* :mod:`~rob1a_filters.gate`: ``NoDetectionGate`` (drops "no detection" readings)
* :mod:`~rob1a_filters.chain`: ``FilterChain`` (with an angle mode for the compass)
* :mod:`~rob1a_filters.chain_spec`: ``parse_chain_spec`` for specs like ``["median:3", "iir:0.6"]``
* :mod:`~rob1a_filters.frequency_response`: ``frequency_response``, ``cutoff_frequency``
* :mod:`~rob1a_filters.angles`: angle wrapping, compass <-> ROS yaw
* :mod:`~rob1a_filters.sensor_filters`: ``SensorFilter`` (gate + chain of one sensor)

:mod:`rob1a_filters.node` holds ``FilterNode`` (``rob1a-filters``) and
:mod:`rob1a_filters.response_plot` the ``rob1a-filter-response`` command.
"""

from rob1a_filters.angles import (
    compass_from_yaw,
    quaternion_from_yaw,
    wrap_degrees,
    wrap_degrees_signed,
    yaw_from_compass,
    yaw_from_quaternion,
)
from rob1a_filters.bias import BiasEstimator
from rob1a_filters.chain import FilterChain
from rob1a_filters.chain_spec import ChainSpec, StageSpec, parse_chain_spec
from rob1a_filters.errors import FilterConfigError, FilterInputError
from rob1a_filters.frequency_response import cutoff_frequency, dc_gain, frequency_response
from rob1a_filters.gate import NoDetectionGate, is_no_detection
from rob1a_filters.linear import FIRFilter, FirstOrderIIR, IIRFilter, LinearFilter, MovingAverage
from rob1a_filters.median import MedianFilter
from rob1a_filters.scalar_filter import ScalarFilter
from rob1a_filters.sensor_filters import SensorFilter, validate_sensor_names

__all__ = [
    "BiasEstimator",
    "ChainSpec",
    "FIRFilter",
    "FilterChain",
    "FilterConfigError",
    "FilterInputError",
    "FirstOrderIIR",
    "IIRFilter",
    "LinearFilter",
    "MedianFilter",
    "MovingAverage",
    "NoDetectionGate",
    "ScalarFilter",
    "SensorFilter",
    "StageSpec",
    "compass_from_yaw",
    "cutoff_frequency",
    "dc_gain",
    "frequency_response",
    "is_no_detection",
    "parse_chain_spec",
    "quaternion_from_yaw",
    "validate_sensor_names",
    "wrap_degrees",
    "wrap_degrees_signed",
    "yaw_from_compass",
    "yaw_from_quaternion",
]
