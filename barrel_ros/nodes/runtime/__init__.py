"""What every node of the suite shares, one idea per module.

========================  ==================================================================
module                    what it holds
========================  ==================================================================
:mod:`.exits`             exit statuses, ``StartupError`` and ``RunError``
:mod:`.params`            parameter declaration with descriptors, the shared run keys, typos
:mod:`.diagnostics`       a node's status on /diagnostics
:mod:`.qos`               the readers' and writers' QoS
:mod:`.links`             start-up links (readiness) and the peers the plant waits for
:mod:`.graph`             the graph check: runs never mix
:mod:`.polled`            polled subscriptions, read in batches
:mod:`.join`              the join of one sample's messages by sample index
:mod:`.run_end`           the run's last sample: where a stream that ends is not a fault
:mod:`.signals`           stop signals, acted on at once
:mod:`.suite_node`        ``SuiteNode``, the base of every node
:mod:`.loop`              the spin loop and the shutdown; one node or several per process
========================  ==================================================================
"""
