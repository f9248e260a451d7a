<?xml version="1.0" encoding="utf-8"?>
<!-- refllab as a NativeActivity: no Java code (hasCode="false"); the activity
     loads lib/arm64-v8a/librefllab.so (android.app.lib_name) and calls its
     ANativeActivity_onCreate. configChanges keeps the activity across a
     rotation: the surface changes size and the swapchain is recreated, instead
     of the activity being destroyed and the probe baked again.
     extractNativeLibs="true" because Debian's zipalign cannot align stored .so
     files to 16 KiB pages. -->
<manifest xmlns:android="http://schemas.android.com/apk/res/android"
    package="org.refllab"
    android:versionCode="1"
    android:versionName="0.1.0">
    <uses-sdk android:minSdkVersion="26" android:targetSdkVersion="34" />
    <!-- Vulkan 1.1 (major << 22 | minor << 12), the renderer's baseline. -->
    <uses-feature android:name="android.hardware.vulkan.version" android:version="0x401000" android:required="true" />
    <application
        android:label="refllab"
        android:hasCode="false"
        android:debuggable="true"
        android:extractNativeLibs="true">
        <activity
            android:name="android.app.NativeActivity"
            android:exported="true"
            android:launchMode="singleTask"
            android:configChanges="orientation|screenSize|screenLayout|smallestScreenSize|keyboardHidden|keyboard|navigation|uiMode|density">
            <meta-data android:name="android.app.lib_name" android:value="refllab" />
            <intent-filter>
                <action android:name="android.intent.action.MAIN" />
                <category android:name="android.intent.category.LAUNCHER" />
            </intent-filter>
        </activity>
    </application>
</manifest>
