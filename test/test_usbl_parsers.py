"""Tests of the pure USBL drivers: parsers, frames, framing, timing."""

import math

from auv_docking.core.models.usbl import from_single
from auv_docking.drivers import frames
from auv_docking.drivers.fix import REASONS, Rejection, UsblFix
from auv_docking.drivers.frames import Mounting
from auv_docking.drivers.lines import parse_line
from auv_docking.drivers.psimssb import nmea_checksum, PsimssbConfig
from auv_docking.drivers.usbllong import UsbllongConfig
from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pytest

# Public examples (sources in the module docstrings).
WATERLINKED = '$PSIMSSB,180554.432,M44,A,,C,N,M,-61.300,39.017,34.026,0.072,T,0.050576,*47'
EVO_1 = ('+++AT:124:USBLLONG,10446.991981,10446.534643,3,-0.0604,-1.0888,-0.5851,'
         '-0.4233,-1.0020,-0.5901,0.0063,0.0269,-0.3295,825,-36,77,1.2375')
EVO_2 = ('+++AT:132:USBLLONG,1325384364.662679,1325384364.401149,2,0.0234,0.3407,-0.1417,'
         '-0.3286,0.0800,-0.1494,-0.0178,0.1164,1.3498,247,-16,388,0.0116')


def ssb(body: str) -> str:
    """Wrap a PSIMSSB body (without '$') with '$' and its checksum."""
    return f'${body}*{nmea_checksum(body)}'


def evo(payload: str) -> str:
    """Prefix an EvoLogics notification with a correct '+++AT:<len>:'."""
    return f'+++AT:{len(payload)}:{payload}'


def reason(result) -> str:
    """Return the rejection reason, failing the test if the result is a fix."""
    assert isinstance(result, Rejection), result
    return result.reason


HEAD_UP = ssb('PSIMSSB,120000.50,B01,A,,C,H,F,3.000,10.000,2.000,0.5,N,,')


# ----- PSIMSSB -----------------------------------------------------------------

def test_waterlinked_example_north_up():
    fix = parse_line(WATERLINKED, 'psimssb')
    assert isinstance(fix, UsblFix)
    assert fix.source == 'M44' and fix.frame == 'enu' and fix.fmt == 'psimssb'
    assert_allclose(fix.position_device, [-61.3, 39.017, -34.026])  # x east, y north, up
    assert fix.t_measure == pytest.approx(18 * 3600 + 5 * 60 + 54.432)
    assert fix.accuracy == pytest.approx(0.072)
    assert fix.travel_time == pytest.approx(0.050576)


def test_head_up_axes_starboard_forward_down_to_flu():
    fix = parse_line(HEAD_UP, 'psimssb')
    assert fix.frame == 'device_body'
    # x = 3 starboard, y = 10 forward, depth 2 -> forward 10, left -3, up -2
    assert_allclose(fix.position_device, [10.0, -3.0, -2.0])
    assert fix.t_measure == pytest.approx(43200.5)
    base = frames.fix_to_base_link(fix, Mounting(lever_arm=(1.0, 0.0, 0.5)))
    assert_allclose(base, [11.0, -3.0, -1.5])


def test_depth_offset_makes_z_device_relative():
    fix = parse_line(HEAD_UP, 'psimssb', PsimssbConfig(depth_offset=2.0))
    assert fix.position_device[2] == pytest.approx(0.0)


@pytest.mark.parametrize('heading_deg, expected', [
    (90.0, [0.0, 10.0]),    # facing east, target north is on the left
    (0.0, [10.0, 0.0]),     # facing north, target ahead
    (180.0, [-10.0, 0.0]),  # facing south, target behind
    (270.0, [0.0, -10.0]),  # facing west, target on the right
])
def test_north_up_needs_compass_heading(heading_deg, expected):
    fix = parse_line(ssb('PSIMSSB,000001.00,B02,A,,C,N,M,0.0,10.0,5.0,,N,,'), 'psimssb')
    yaw = frames.compass_heading_to_yaw(math.radians(heading_deg))
    base = frames.fix_to_base_link(fix, Mounting(), yaw=yaw)
    assert_allclose(base[:2], expected, atol=1e-12)
    assert base[2] == pytest.approx(-5.0)
    assert fix.accuracy is None


def test_world_fix_without_yaw_is_an_error():
    fix = parse_line(WATERLINKED, 'psimssb')
    with pytest.raises(ValueError, match='yaw'):
        frames.fix_to_base_link(fix, Mounting())


@pytest.mark.parametrize('line, why', [
    (WATERLINKED.replace('-61.300', '-61.301'), 'checksum'),
    (WATERLINKED[:-3], 'checksum'),                      # no checksum at all
    (WATERLINKED[:-1] + '8', 'checksum'),
    (ssb('PSIMSSB,121826.836,M21,V,NRy,C,H,M,,,,,N,,'), 'status_invalid'),
    (ssb('PSIMSSB,121826.836,M21,X,,C,H,M,1,2,3,,N,,'), 'status_invalid'),
    (ssb('PSIMSSB,121826.836,M21,A,NRy,C,H,M,1,2,3,,N,,'), 'error_code'),
    (ssb('PSIMSSB,121826.836,M21,A,,C,H,P,1,2,3,,N,,'), 'status_invalid'),
    (ssb('PSIMSSB,121826.836,M21,A,,C,H,M,1,2,3,,N'), 'truncated'),
    (ssb('PSIMSSB,121826.836,M21,A'), 'truncated'),
    (ssb('PSIMSSB,121826.836,M21,A,,C,H,M,1,2,3,,N,,,'), 'garbage'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,,,,20.000,T,0.003731,'), 'empty_field'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,nan,1,2,1,N,,'), 'nan'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,1,inf,2,1,N,,'), 'nan'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,1,2,x3,1,N,,'), 'bad_number'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,20000,2,3,1,N,,'), 'out_of_range'),
    (ssb('PSIMSSB,253733.036,M17,A,,C,N,F,1,2,3,1,N,,'), 'out_of_range'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,N,F,1,2,3,-1,N,,'), 'out_of_range'),
    (ssb('PSIMSSB,0837,M17,A,,C,N,F,1,2,3,1,N,,'), 'bad_number'),
    (ssb('PSIMSSB,083733.036,M17,A,,U,E,F,1,2,3,1,N,,'), 'unsupported'),
    (ssb('PSIMSSB,083733.036,M17,A,,C,E,F,1,2,3,1,N,,'), 'unsupported'),
    (ssb('PSIMSSB,121826.836,M21,A,,D,N,F,1814.33567,N,06847.28996,W,0.000,20.000,N,,'),
     'unsupported'),
    ('$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47', 'not_a_fix'),
    ('hello world', 'garbage'),
    ('', 'garbage'),
])
def test_psimssb_rejections(line, why):
    assert reason(parse_line(line, 'psimssb')) == why


def test_psimssb_tolerated_error_code_and_missing_checksum():
    line = ssb('PSIMSSB,121826.836,M21,A,NRy,C,H,M,1,2,3,,N,,')
    assert isinstance(parse_line(line, 'psimssb', PsimssbConfig(
        accept_error_codes=frozenset({'NRy'}))), UsblFix)
    assert isinstance(parse_line(HEAD_UP[:-3], 'psimssb',
                                 PsimssbConfig(require_checksum=False)), UsblFix)
    assert isinstance(parse_line(HEAD_UP.lower().replace('$psimssb', '$PSIMSSB')
                                 .replace(',c,h,f,', ',C,H,F,').replace(',n,,', ',N,,')
                                 .replace(',b01,', ',B01,').replace(',a,', ',A,'),
                                 'psimssb'), UsblFix)


def test_unknown_transponder_is_left_to_the_caller():
    fix = parse_line(ssb('PSIMSSB,000000.00,B99,A,,C,H,M,1,2,3,,N,,'), 'psimssb')
    assert fix.source == 'B99'


def test_garbage_before_the_sentence_and_bytes_input():
    assert isinstance(parse_line(b'\x00\x07junk' + HEAD_UP.encode() + b'\r', 'psimssb'),
                      UsblFix)
    assert reason(parse_line(b'\xff' + HEAD_UP.encode(), 'psimssb')) == 'garbage'


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match='max_range'):
        PsimssbConfig(max_range=-1.0)
    with pytest.raises(ValueError, match='accept_filters'):
        PsimssbConfig(accept_filters=frozenset({'X'}))
    with pytest.raises(ValueError, match='min_integrity'):
        UsbllongConfig(min_integrity=float('nan'))


# ----- USBLLONG ----------------------------------------------------------------

@pytest.mark.parametrize('line', [EVO_1, EVO_2])
def test_evologics_samples_frame_and_units(line):
    fix = parse_line(line, 'usbllong')
    assert isinstance(fix, UsblFix) and fix.frame == 'device_body'
    tok = line.split(':', 2)[2].split(',')
    xyz, enu = np.array(tok[4:7], float), np.array(tok[7:10], float)
    roll, pitch, yaw = (float(v) for v in tok[10:13])
    # The device frame claim: ENU = Rz(yaw) Ry(pitch) Rx(roll) XYZ.
    assert_allclose(frames.rpy_matrix(roll, pitch, yaw) @ xyz, enu, atol=2e-4)
    # Propagation time is one-way, in microseconds: |XYZ| / t ~ sound speed.
    assert 1400.0 < np.linalg.norm(xyz) / fix.travel_time < 1600.0
    assert fix.t_measure == pytest.approx(float(tok[2]))
    assert fix.t_device_now == pytest.approx(float(tok[1]))
    enu_fix = parse_line(line, 'usbllong', UsbllongConfig(use_enu=True))
    assert enu_fix.frame == 'enu'
    assert_allclose(enu_fix.position_device, enu)


def test_evologics_enu_to_body_matches_device_to_body():
    # A device mounted aligned with base_link, vehicle attitude = device attitude:
    # both routes must give the same body vector.
    fix_xyz = parse_line(EVO_2, 'usbllong')
    fix_enu = parse_line(EVO_2, 'usbllong', UsbllongConfig(use_enu=True))
    mount = Mounting(lever_arm=(0.2, 0.0, -0.1))
    via_device = frames.fix_to_base_link(fix_xyz, mount)
    via_world = frames.fix_to_base_link(fix_enu, mount, yaw=1.3498, roll=-0.0178, pitch=0.1164)
    assert_allclose(via_device, via_world, atol=2e-4)


def test_evologics_bare_notification_without_at_prefix():
    fix = parse_line(EVO_1.split(':', 2)[2], 'usbllong')
    assert fix.source == '3'


BASE = ('USBLLONG,20.5,20.0,7,1.0,2.0,-3.0,1.0,2.0,-3.0,0.0,0.0,0.0,2500,-40,150,0.3')


@pytest.mark.parametrize('line, why', [
    ('+++AT:125:' + EVO_1.split(':', 2)[2], 'length'),
    ('+++AT:x:' + BASE, 'garbage'),
    (evo(BASE.rsplit(',', 1)[0]), 'truncated'),
    (evo(BASE + ',1'), 'garbage'),
    (evo(BASE.replace('1.0,2.0,-3.0,1.0', 'nan,2.0,-3.0,1.0', 1)), 'nan'),
    (evo(BASE.replace(',2500,', ',inf,')), 'nan'),
    (evo(BASE.replace(',2500,', ',-5,')), 'out_of_range'),
    (evo(BASE.replace('20.5,20.0', '19.0,20.0')), 'out_of_range'),
    (evo(BASE.replace('1.0,2.0,-3.0,1.0', '1e5,2.0,-3.0,1.0', 1)), 'out_of_range'),
    (evo(BASE.replace('0.0,0.0,0.0', '0.0,9.0,0.0')), 'out_of_range'),
    (evo(BASE.replace(',0.3', ',-0.3')), 'out_of_range'),
    (evo(BASE.replace(',7,', ',,')), 'empty_field'),
    (evo(BASE.replace(',7,', ',x7,')), 'bad_number'),
    (evo(BASE.replace(',-40,', ',,')), 'empty_field'),
    ('+++AT:9:RECVSTART', 'not_a_fix'),
    ('+++AT:32:RECVEND,1853461060,139376,-36,77', 'not_a_fix'),
    ('\x01\x02 noise', 'garbage'),
])
def test_usbllong_rejections(line, why):
    assert reason(parse_line(line, 'usbllong')) == why


def test_usbllong_min_integrity():
    line = evo(BASE)
    assert isinstance(parse_line(line, 'usbllong'), UsblFix)
    assert reason(parse_line(line, 'usbllong', UsbllongConfig(min_integrity=200))) \
        == 'status_invalid'


def test_unknown_format_and_wrong_config():
    assert reason(parse_line(HEAD_UP, 'nmea0183')) == 'unknown_format'
    assert reason(parse_line(HEAD_UP, 'psimssb', UsbllongConfig())) == 'unknown_format'
    assert reason(parse_line(12345, 'psimssb')) == 'garbage'


# ----- Property: parse_line never raises ---------------------------------------

SAMPLES = [WATERLINKED, HEAD_UP, EVO_1, EVO_2, evo(BASE)]


@st.composite
def mutated_lines(draw):
    """Draw a sample line with random deletions, insertions and replacements."""
    text = list(draw(st.sampled_from(SAMPLES)))
    for _ in range(draw(st.integers(0, 6))):
        op = draw(st.sampled_from(['del', 'ins', 'rep']))
        i = draw(st.integers(0, max(0, len(text) - 1)))
        ch = draw(st.characters(codec='latin-1')) if draw(st.booleans()) \
            else draw(st.sampled_from(list(',.*$-+:0123456789AVCHNMFPTe')))
        if op == 'del' and text:
            del text[i]
        elif op == 'ins':
            text.insert(i, ch)
        elif text:
            text[i] = ch
    return ''.join(text)


@settings(max_examples=600, deadline=None)
@given(line=st.one_of(mutated_lines(), st.text(max_size=200), st.binary(max_size=200)),
       fmt=st.sampled_from(['psimssb', 'usbllong']))
def test_parse_line_never_raises(line, fmt):
    result = parse_line(line, fmt)
    if isinstance(result, Rejection):
        assert result.reason in REASONS
    else:
        assert isinstance(result, UsblFix)
        assert np.all(np.isfinite(result.position_device))


# ----- Frames ------------------------------------------------------------------

def test_mounting_90_deg_yaw_and_lever_arm():
    mount = Mounting(lever_arm=(0.5, 0.0, -0.2), yaw=math.pi / 2)
    # device x points to the vehicle's left
    assert_allclose(frames.device_to_base_link([1.0, 0.0, 0.0], mount), [0.5, 1.0, -0.2],
                    atol=1e-12)
    assert_allclose(frames.device_to_base_link([0.0, 1.0, 0.0], mount), [-0.5, 0.0, -0.2],
                    atol=1e-12)


def test_mounting_upside_down_roll_pi():
    mount = Mounting(roll=math.pi)
    assert_allclose(frames.device_to_base_link([0.0, 1.0, 1.0], mount), [0.0, -1.0, -1.0],
                    atol=1e-12)


def test_mounting_pitch_down_90():
    mount = Mounting(pitch=math.pi / 2)  # device x points down
    assert_allclose(frames.device_to_base_link([1.0, 0.0, 0.0], mount), [0.0, 0.0, -1.0],
                    atol=1e-12)


@pytest.mark.parametrize('kwargs, name', [
    ({'yaw': 4.0}, 'yaw'),
    ({'yaw': -math.pi}, 'yaw'),
    ({'roll': float('nan')}, 'roll'),
    ({'pitch': 'x'}, 'pitch'),
    ({'lever_arm': (0.0, 0.0)}, 'lever_arm'),
    ({'lever_arm': (0.0, float('inf'), 0.0)}, r'lever_arm\[1\]'),
])
def test_mounting_validation_names_field(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Mounting(**kwargs)


def test_mounting_accepts_pi():
    assert Mounting(yaw=math.pi).yaw == math.pi


def test_world_enu_to_base_link():
    enu = frames.world_to_base_link([0.0, 10.0, -1.0], math.pi / 2, Mounting())
    assert_allclose(enu, [10.0, 0.0, -1.0], atol=1e-12)


def test_world_to_body_with_roll():
    # roll = +pi/2 about x (FLU): the left side points up, so a target straight
    # above the vehicle lies along body +y: R^T (0, 0, 1) = (0, 1, 0), R = Rx(pi/2).
    body = frames.world_to_base_link([0.0, 0.0, 1.0], 0.0, Mounting(), roll=math.pi / 2)
    assert_allclose(body, [0.0, 1.0, 0.0], atol=1e-12)


def test_wrap_and_compass():
    assert frames.wrap_angle(-math.pi) == math.pi
    assert frames.wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert frames.compass_heading_to_yaw(0.0) == pytest.approx(math.pi / 2)
    assert frames.compass_heading_to_yaw(math.pi / 2) == pytest.approx(0.0)
    assert frames.compass_heading_to_yaw(math.pi) == pytest.approx(-math.pi / 2)


@pytest.mark.parametrize('yaw, d_i', [(0.0, (-1.0, 0.0)), (math.pi / 2, (0.0, -1.0)),
                                      (math.pi, (1.0, 0.0))])
def test_single_transponder_suite_puts_t_l_on_the_left(yaw, d_i):
    # The vehicle faces the station straight ahead (10 m); d_I points from the
    # station back towards the vehicle. Then t_l is on the left, t_r on the right
    # (core.models.usbl.from_single, Sec. 2.3, with the body direction d = R(yaw)^T d_I).
    c, s = math.cos(yaw), math.sin(yaw)
    d = (c * d_i[0] + s * d_i[1], -s * d_i[0] + c * d_i[1])
    t_l, t_r = from_single((10.0, 0.0), d, 2.0)
    assert_allclose(t_l, [10.0, 1.0], atol=1e-12)
    assert_allclose(t_r, [10.0, -1.0], atol=1e-12)


def test_fix_is_frozen_and_validated():
    fix = parse_line(HEAD_UP, 'psimssb')
    with pytest.raises(ValueError):
        fix.position_device[0] = 1.0
    with pytest.raises(ValueError, match='frame'):
        UsblFix('B01', [0, 0, 0], 'ned', 0.0)
    with pytest.raises(ValueError, match='shape'):
        UsblFix('B01', [0, 0], 'enu', 0.0)
    with pytest.raises(ValueError, match='reason'):
        Rejection('bogus')


def test_drivers_import_no_ros():
    import ast
    import pathlib
    import auv_docking.drivers as drivers
    for path in pathlib.Path(drivers.__file__).parent.glob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or '']
            for name in names:
                top = name.split('.')[0]
                assert top != 'rclpy' and not top.endswith('_msgs'), (path.name, name)
