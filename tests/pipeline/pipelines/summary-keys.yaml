# Stages that print the JSON results hipode-augment and hipode-learn will print (with /bin/echo,
# no bus), one with an unexpected JSON and one with none: the summary of hipode-launch shows what
# it knows and "-" for the rest (tests/pipeline/launch_test.cpp).
name: summary-keys
domain: 198
stages:
  - name: augment/shard0
    role: augmenter
    exe: /bin/echo
    bus: false
    args: ['{"name":"augment/shard0","real_received":40000,"synthetic_published":1234,"candidates":5000,"accepted":1234,"rejected":3766,"acceptance_rate":0.2468,"value_lift":0.75}']
  - name: learn/td3bc-synthetic
    role: consumer
    exe: /bin/echo
    bus: false
    after: [augment/shard0:done]
    args: ['{"name":"learn/td3bc-synthetic","algo":"td3bc","real_received":80000,"synthetic_received":2468,"steps":10000,"last_score":51.25,"best_score":57.5,"last_return_mean":1650.5,"last_return_std":80.25,"run_dir":"x"}']
  - name: odd
    role: consumer
    exe: /bin/echo
    bus: false
    args: ['{"unexpected":[1,2,3],"rows":"many"}']
  - name: silent
    role: tool
    exe: /bin/true
    bus: false
    required: false
  - name: with-env
    role: consumer
    exe: /bin/sh
    bus: false
    env: {HIPODE_TEST_ROWS: "77", HIPODE_TEST_STAGE: "${stage}"}
    args: [-c, 'echo "{\"rows\": $HIPODE_TEST_ROWS, \"stage\": \"$HIPODE_TEST_STAGE\"}"']
