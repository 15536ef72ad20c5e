"""Publish or subscribe std_msgs/String on a topic, for the domain test.

Usage: chatter.py pub TOPIC TEXT    publishes TEXT at 20 Hz; prints SUBS <n>
                                    whenever its matched subscription count changes
       chatter.py sub TOPIC         prints READY, then GOT <text> per message and
                                    PUBS <n> whenever the topic's publisher count changes
Both run until SIGINT/SIGTERM.
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String


def main():
    mode, topic = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node(f'chatter_{mode}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    last = [-1]

    def report(label, n):
        if n != last[0]:
            last[0] = n
            print(f'{label} {n}', flush=True)

    try:
        if mode == 'pub':
            pub = node.create_publisher(String, topic, qos)
            text = sys.argv[3]

            def tick():
                report('SUBS', pub.get_subscription_count())
                pub.publish(String(data=text))
            node.create_timer(0.05, tick)
        else:
            node.create_subscription(String, topic, lambda m: print('GOT ' + m.data, flush=True), qos)
            node.create_timer(0.05, lambda: report('PUBS', node.count_publishers(topic)))
            print('READY', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
