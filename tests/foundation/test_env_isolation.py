"""The environment keeps DDS discovery on localhost and runs apart by domain."""
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

HELPERS = Path(__file__).resolve().parent / 'helpers'
FASTDDS_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def sourced_env(repo_root, **preset):
    """The environment of a clean bash after `source ros_ws/env.sh`."""
    base = {'HOME': os.environ.get('HOME', '/root'), 'PATH': '/usr/local/bin:/usr/bin:/bin'}
    base.update(preset)
    out = subprocess.run(['bash', '-c', 'source ros_ws/env.sh >/dev/null && env -0'],
                         cwd=repo_root, env=base, capture_output=True, check=True, timeout=60)
    pairs = (item.split('=', 1) for item in out.stdout.decode().split('\0') if '=' in item)
    return dict(pairs)


def test_env_sh_exports_localhost_discovery_and_profile(repo_root):
    env = sourced_env(repo_root)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['RMW_IMPLEMENTATION'] == 'rmw_fastrtps_cpp'
    assert 'ROS_DOMAIN_ID' not in env
    assert Path(env['VIRTUAL_ENV']) == repo_root / 'ros_ws' / '.venv'
    assert str(repo_root / 'ros_ws' / '.venv') in env['AMENT_PREFIX_PATH'].split(':')
    assert str(repo_root / 'ros_ws' / '.venv') in env['CMAKE_PREFIX_PATH'].split(':')

    profile = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    assert profile == repo_root / 'ros_ws' / 'config' / 'fastdds_fast_discovery.xml'
    root = ET.parse(profile).getroot()  # parses as XML
    assert root.tag == f'{FASTDDS_NS}dds'
    # Fast DDS's own log lines go to stderr: stdout is the commands' (JSON, CSV) alone.
    consumer = root.find(f'{FASTDDS_NS}log/{FASTDDS_NS}consumer')
    assert root.findtext(f'{FASTDDS_NS}log/{FASTDDS_NS}use_default') == 'FALSE'
    assert consumer.findtext(f'{FASTDDS_NS}class') == 'StdoutErrConsumer'
    assert consumer.findtext(f'{FASTDDS_NS}property/{FASTDDS_NS}value') == 'Log::Kind::Info'
    participants = root.findall(f'{FASTDDS_NS}profiles/{FASTDDS_NS}participant')
    assert [p.get('is_default_profile') for p in participants] == ['true']
    disc = participants[0].find(f'{FASTDDS_NS}rtps/{FASTDDS_NS}builtin/{FASTDDS_NS}discovery_config')
    assert disc.findtext(f'{FASTDDS_NS}initialAnnouncements/{FASTDDS_NS}count') == '20'
    assert disc.findtext(f'{FASTDDS_NS}initialAnnouncements/{FASTDDS_NS}period/{FASTDDS_NS}nanosec') == '100000000'
    assert disc.findtext(f'{FASTDDS_NS}leaseAnnouncement/{FASTDDS_NS}nanosec') == '500000000'
    # A node paused for a minute (SIGSTOP, a debugger) stays in the graph (tests/hostile/
    # test_stalled_stage.py).
    assert disc.findtext(f'{FASTDDS_NS}leaseDuration/{FASTDDS_NS}sec') == '120'


def test_env_sh_keeps_user_settings_and_puts_humps_on_path(repo_root):
    env = sourced_env(repo_root, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_DOMAIN_ID='42',
                      FASTRTPS_DEFAULT_PROFILES_FILE='/somewhere/mine.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert env['ROS_DOMAIN_ID'] == '42'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == '/somewhere/mine.xml'
    lib_dir = repo_root / 'ros_ws' / 'install' / 'humps_sim' / 'lib' / 'humps_sim'
    assert str(lib_dir) in env['PATH'].split(':')
    found = subprocess.run(['bash', '-c', 'source ros_ws/env.sh >/dev/null && command -v humps'],
                           cwd=repo_root, env={'HOME': env['HOME'], 'PATH': '/usr/bin:/bin'},
                           capture_output=True, text=True, timeout=60)
    assert found.stdout.strip() == str(lib_dir / 'humps')


def test_env_sh_is_sourceable_from_any_directory(repo_root, tmp_path):
    out = subprocess.run(['bash', '-c', f'source {repo_root}/ros_ws/env.sh && source {repo_root}/ros_ws/env.sh '
                          '&& python -c "import rclpy, humps_msgs.msg; print(rclpy.__name__)" && echo "$PATH"'],
                         cwd=tmp_path, env={'HOME': os.environ.get('HOME', '/root'), 'PATH': '/usr/bin:/bin'},
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split('\n')
    assert lines[0] == 'rclpy'
    path = lines[1].split(':')
    assert len(path) == len(set(path)), 'sourcing twice must not grow PATH'


def test_two_domains_do_not_see_each_other(ros_process, ros_env, ros_domain_id):
    # Another domain in 1..100, never the session's.
    other_id = ros_domain_id + 50 if ros_domain_id <= 50 else ros_domain_id - 50
    other = dict(ros_env, ROS_DOMAIN_ID=str(other_id))
    topic = '/humps_test/domain_chatter'
    sub_same = ros_process(HELPERS / 'chatter.py', 'sub', topic, name='sub_same_domain')
    sub_other = ros_process(HELPERS / 'chatter.py', 'sub', topic, env=other, name='sub_other_domain')
    sub_same.expect(r'^READY$')
    sub_other.expect(r'^READY$')
    pub = ros_process(HELPERS / 'chatter.py', 'pub', topic, f'hello from domain {ros_domain_id}')
    # Positive control: the same domain discovers the publisher and hears ten
    # messages (0.5 s of them) while the other domain listens just as long.
    sub_same.expect(r'^PUBS 1$', timeout=20)
    sub_same.expect(rf'^GOT hello from domain {ros_domain_id}$', timeout=20, count=10)
    pub.stop()
    sub_same.stop()
    sub_other.stop()

    assert not [line for line in sub_other.lines if line.startswith('GOT')], sub_other.output()
    assert [line for line in sub_other.lines if line.startswith('PUBS')] in ([], ['PUBS 0']), sub_other.output()
    # The publisher never matched more than the one subscriber in its domain.
    assert {line for line in pub.lines if line.startswith('SUBS')} <= {'SUBS 0', 'SUBS 1'}, pub.output()
    for p in (pub, sub_same, sub_other):
        assert 'XMLPARSER' not in p.stderr, p.output()  # the profile loaded cleanly
